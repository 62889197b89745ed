"""The state message built from a loop snapshot (off the control thread)."""

from __future__ import annotations

import math
import time

from app.api.messages import (
    CameraState,
    FloorRobotState,
    GantryRobotState,
    LinkState,
    MemoryOrigin,
    MemoryState,
    RecordingState,
    StateMessage,
    ViewpointState,
    VisibilityState,
    ZoomState,
)
from app.control.cell_controller import CellStep
from app.loop.learning_camera import TickReport, ViewpointParameters
from app.runtime.control_port import CoreState
from app.service import Service

VIEW_LIMITS = ViewpointParameters()  # the service's LearningCamera takes the defaults
LOS_CLEARANCE_SHOWN_M = 1.0  # [m] a line of sight that was not measured shows this far clear
#: The links before the link monitor's first reading reached a snapshot: not known yet.
UNKNOWN_LINKS = {robot: {"driver": "unknown", "connected": False} for robot in ("fr", "gr")}


def state_message(
    service: Service,
    core_state: CoreState,
    *,
    controller: bool,
    controller_name: str | None,
    observers: int,
) -> StateMessage:
    """The ``state`` message for one connection (or the REST state)."""
    snapshot, memory = core_state.snapshot, core_state.memory
    report = snapshot.report
    cell = report.cell
    nominal = service.settings.nominal_zoom_m
    age = None
    if snapshot.input_received_at is not None:
        age = (time.monotonic() - snapshot.input_received_at) * 1000.0
    units = memory.units
    return StateMessage(
        tick=snapshot.tick,
        time=snapshot.time,
        seq_ack=snapshot.seq_ack,
        operator=snapshot.operator,
        tool=snapshot.tool,
        mode=snapshot.decision.mode,
        halt_reason=snapshot.decision.halt_reason,
        holding=snapshot.decision.holding,
        holds=snapshot.holds,
        estop_by=snapshot.estop_by,
        estop_reset_by=snapshot.estop_reset_by,
        zoom=ZoomState(
            nominal=nominal,
            learned_offset=report.learned_offset,
            commanded=report.commanded,
            desired=report.desired,
            actual=cell.zoom_distance,
        ),
        viewpoint=_viewpoint(report),
        pointing_error_deg=cell.pointing_error_deg,
        gr=GantryRobotState(q=cell.gr_q.tolist(), tool_position=cell.tool_position.tolist()),
        fr=FloorRobotState(
            q=cell.fr_q.tolist(),
            camera_position=cell.camera_position.tolist(),
            camera_direction=cell.camera_direction.tolist(),
        ),
        clearance_m=cell.fr_clearance,
        memory=MemoryState(
            units=units,
            revision=memory.committed_revision,
            max_units=service.settings.max_memory_units,
            full=memory.full,
            origin=MemoryOrigin(**memory.origin) if memory.origin else None,
        ),
        input_age_ms=age,
        late_ticks=snapshot.late_ticks,
        worst_lateness_ms=snapshot.worst_lateness * 1000.0,
        controller=controller,
        controller_name=controller_name,
        observers=observers,
        links={name: LinkState(**figures) for name, figures in (snapshot.links or UNKNOWN_LINKS).items()},
        visibility=VisibilityState(
            visible=cell.visible,
            clearance_m=min(cell.los_clearance_m, LOS_CLEARANCE_SHOWN_M),
            blockers=list(cell.los_blockers),
            share_last_minute=snapshot.visible_share,
        ),
        recording=_recording(core_state),
        camera=_camera(service, cell),
    )


def _camera(service: Service, cell: CellStep) -> CameraState:
    calibration = service.camera
    pixel = calibration.pixel(cell.camera_rotation, cell.camera_position, cell.tool_position)
    return CameraState(
        tool_pixel=list(pixel) if pixel is not None else None,
        width=calibration.width,
        height=calibration.height,
    )


def _recording(core_state: CoreState) -> RecordingState | None:
    facts = core_state.recording
    if facts is None:
        return None
    return RecordingState(file=facts.file, bytes=facts.bytes, dropped=facts.dropped, error=facts.error)


def _degrees(pair: tuple[float, float]) -> list[float]:
    return [math.degrees(pair[0]), math.degrees(pair[1])]


def _viewpoint(report: TickReport) -> ViewpointState:
    """The viewpoint offsets of a tick [deg]; the limits are the service's (the defaults)."""
    limits = VIEW_LIMITS
    return ViewpointState(
        learned=_degrees(report.view_learned),
        commanded=_degrees(report.view_commanded),
        desired=_degrees(report.view_desired),
        applied=_degrees(report.cell.viewpoint_offset),
        limits=_degrees((limits.max_azimuth, limits.max_elevation)),
    )
