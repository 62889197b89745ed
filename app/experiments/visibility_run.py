"""One run of a visibility course: the real two-robot controller in simulated time.

Each tick records both robots' joint positions (model order, measured at the tick's
start, so that visibility can be recomputed from the URDFs), whether the tool point was
visible, the line-of-sight clearance and its blockers, the pointing error and the least
collision clearance of either robot.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from app.control import CameraControlParameters, CellController
from app.drivers.simulated_servo import simulated_drivers
from app.experiments.visibility_courses import course_axes, course_steps
from app.kinematics import CellModel

TOOL = "laser_vibrometer"
ZOOM_M = 1.0  # [m] the camera tracks at the nominal zoom


@dataclass
class VisibilityRun:
    """The per-tick columns of one course run (lengths in metres, angles in radians)."""

    course: str
    avoidance: bool
    dt: float  # [s]
    stop_distance: float  # [m] the collision levels' least clearance (level (c))
    step: list[str] = field(default_factory=list)
    fr_q: list[np.ndarray] = field(default_factory=list)
    gr_q: list[np.ndarray] = field(default_factory=list)
    visible: list[bool] = field(default_factory=list)
    in_view: list[bool] = field(default_factory=list)
    los_clearance: list[float] = field(default_factory=list)  # [m], capped
    blockers: list[tuple[str, ...]] = field(default_factory=list)
    pointing_error_deg: list[float] = field(default_factory=list)
    clearance: list[float] = field(default_factory=list)  # [m] least FR or GR clearance (capped)

    def __len__(self) -> int:
        return len(self.step)

    def summary(self) -> dict[str, Any]:
        """The JSON row of this run."""
        visible = np.asarray(self.visible)
        return {
            "course": self.course,
            "avoidance": self.avoidance,
            "ticks": len(self),
            "visible_ratio": round(float(visible.mean()), 5),
            "min_los_clearance_m": round(float(min(self.los_clearance)), 4),
            "occluded_ticks": int((~visible).sum()),
            "pointing_error_p99_deg": round(float(np.percentile(self.pointing_error_deg, 99)), 3),
            "min_clearance_m": round(float(min(self.clearance)), 4),
            "stalled_moves": sum(label.endswith("(stalled)") for label in self.step),
        }

    def to_json(self, digits: int = 6) -> dict[str, Any]:
        """JSON-safe columns, floats rounded to ``digits`` decimals."""

        def rounded(values: Any) -> Any:
            return np.round(np.asarray(values, dtype=float), digits).tolist()

        return {
            "course": self.course,
            "avoidance": self.avoidance,
            "dt_s": self.dt,
            "step": list(self.step),
            "fr_q_rad": rounded(self.fr_q),
            "gr_q": rounded(self.gr_q),
            "visible": [bool(v) for v in self.visible],
            "in_view": [bool(v) for v in self.in_view],
            "los_clearance_m": rounded(self.los_clearance),
            "blockers": [list(b) for b in self.blockers],
            "pointing_error_deg": rounded(self.pointing_error_deg),
            "clearance_m": rounded(self.clearance),
        }


def run_course(cell: CellModel, course: str, avoidance: bool, rate: float = 100.0) -> VisibilityRun:
    """Run ``course`` once on fresh simulated robots, occlusion avoidance on or off."""
    dt = 1.0 / rate
    cell.select_tool(TOOL)
    fr, gr = simulated_drivers(cell, dt)
    controller = CellController(cell, fr, gr, dt, CameraControlParameters(sight_avoidance=avoidance))
    stop = min(controller.camera.parameters.stop_distance, controller.jog.parameters.stop_distance)
    run = VisibilityRun(course, avoidance, dt, stop)
    locations = {name: np.array(loc.position) for name, loc in cell.description.locations.items()}

    def tool_position() -> np.ndarray:
        return controller.configuration.frame_position(cell.tool_frame)

    steps = course_steps(course, locations)
    for label, axes in course_axes(steps, tool_position, dt, controller.jog.parameters.max_speed):
        step = controller.step(axes, ZOOM_M)
        run.step.append(label)
        run.fr_q.append(step.fr_q)
        run.gr_q.append(step.gr_q)
        run.visible.append(step.visible)
        run.in_view.append(step.los_in_view)
        run.los_clearance.append(step.los_clearance_m)
        run.blockers.append(step.los_blockers)
        run.pointing_error_deg.append(step.pointing_error_deg)
        run.clearance.append(min(step.fr_clearance, step.gr_clearance))
    return run
