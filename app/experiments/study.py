"""The operator study's loop: every visit under Algorithm 1, for one learner at a time.

Per visit: the GR stops at the visit's point (:class:`~app.experiments.zoom_plant.ZoomPlant`;
the camera has converged to the memory's zoom on the way), the operator looks for
``look_time`` seconds, and the *zoom error on arrival* is |measured − preferred|. If it
exceeds their tolerance they correct (one *intervention*): the real
:class:`~app.loop.learning_camera.LearningCamera` runs tick by tick while they push the
zoom axis, training the memory, until they are satisfied or give up; the *time spent
correcting* runs from the first push to the end of the episode. An operator with a
viewpoint preference then looks at each angle the same way and corrects it (one
intervention per angle) when it is off by more than their viewpoint tolerance.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from app.experiments.learners import Memory
from app.experiments.simulated_operator import SimulatedOperator
from app.experiments.visits import Visit
from app.experiments.zoom_plant import ZoomPlant
from app.loop.joystick import NEUTRAL, JoystickInput
from app.loop.learning_camera import LearningCamera, ZoomParameters


@dataclass(frozen=True)
class VisitOutcome:
    """What happened at one visit; lengths in metres, times in seconds."""

    session: int
    operator: int
    arrival_error: float  # [m] |measured − preferred| when the operator looks
    corrected: bool  # a zoom intervention
    correcting_time: float  # [s]
    gave_up: bool  # pushed for give_up_time without getting there (zoom or viewpoint)
    view_corrections: int = 0  # viewpoint correction episodes (one per angle corrected)
    view_arrival_error: float = 0.0  # [rad] mean |applied − preferred| of the two angles


@dataclass(frozen=True)
class SessionFigures:
    """One session of a learner, averaged over the operators."""

    session: int
    interventions: float  # correction episodes per operator, zoom and viewpoint together
    correcting_time: float  # [s] per operator
    arrival_error: float  # [m] mean over all visits
    gave_up: int  # episodes abandoned, all operators
    view_interventions: float = 0.0  # of them, viewpoint episodes per operator
    view_arrival_error_deg: float = 0.0  # [deg] mean viewpoint error on arrival


def run_visits(
    memory: Memory,
    operators: Sequence[SimulatedOperator],
    visits: Sequence[Visit],
    *,
    dt: float = 0.01,
    zoom: ZoomParameters | None = None,
    look_time: float = 0.5,
    seed: int = 0,
    on_visit: Callable[[], None] | None = None,
) -> list[VisitOutcome]:
    """Run every visit in order over one memory; the noise of visit v depends on (seed, v)."""
    zoom = zoom or ZoomParameters()
    plant = ZoomPlant(dt, distance=zoom.nominal, rng=np.random.default_rng([seed, 1 << 30]))
    camera = LearningCamera(plant, memory, zoom)  # type: ignore[arg-type]  # duck-typed cell
    look_ticks = round(look_time / dt)
    outcomes = []
    for number, visit in enumerate(visits):
        operator = operators[visit.operator]
        rng = np.random.default_rng([seed, number])
        memory.start_visit()
        plant.place_tool(visit.position)
        report = camera.tick(NEUTRAL, operator.name, visit.tool)
        plant.distance = report.commanded  # converged during the GR's travel
        plant.viewpoint = np.array(report.view_commanded)
        for _ in range(look_ticks):
            report = camera.tick(NEUTRAL, operator.name, visit.tool)
        preferred = zoom.nominal + operator.preferred_offset(visit.tool, visit.position)
        error = abs(report.cell.zoom_distance - preferred)
        corrected, time, gave_up = error > operator.tolerance, 0.0, False
        if corrected:
            hand = operator.start_correction(preferred, dt, rng)
            while not hand.done:
                axis = operator.shake(hand.axis(report.cell.zoom_distance), rng)
                joystick = JoystickInput(zoom=axis, deadman=axis != 0.0)
                report = camera.tick(joystick, operator.name, visit.tool)
                time += dt
            gave_up = not hand.satisfied
        views, view_error = 0, 0.0
        if operator.view_preferences is not None:
            wanted = operator.preferred_viewpoint(visit.tool, visit.position)
            view_error = float(np.mean(np.abs(np.subtract(report.cell.viewpoint_offset, wanted))))
            for axis in (0, 1):
                if abs(report.cell.viewpoint_offset[axis] - wanted[axis]) <= operator.view_tolerance:
                    continue
                views += 1
                hand = operator.start_view_correction(wanted[axis], dt, rng)
                while not hand.done:
                    push = operator.shake(hand.axis(report.cell.viewpoint_offset[axis]), rng)
                    joystick = JoystickInput(deadman=push != 0.0, **{_VIEW_AXES[axis]: push})
                    report = camera.tick(joystick, operator.name, visit.tool)
                    time += dt
                gave_up = gave_up or not hand.satisfied
        outcomes.append(
            VisitOutcome(visit.session, visit.operator, error, corrected, time, gave_up, views, view_error)
        )
        if on_visit is not None:
            on_visit()
    return outcomes


_VIEW_AXES = ("view_azimuth", "view_elevation")


def session_figures(outcomes: Sequence[VisitOutcome], operators: int) -> list[SessionFigures]:
    """Per-session figures, averaged over the operators."""
    figures = []
    for session in sorted({o.session for o in outcomes}):
        rows = [o for o in outcomes if o.session == session]
        figures.append(
            SessionFigures(
                session=session,
                interventions=sum(int(o.corrected) + o.view_corrections for o in rows) / operators,
                correcting_time=sum(o.correcting_time for o in rows) / operators,
                arrival_error=float(np.mean([o.arrival_error for o in rows])),
                gave_up=sum(o.gave_up for o in rows),
                view_interventions=sum(o.view_corrections for o in rows) / operators,
                view_arrival_error_deg=float(np.degrees(np.mean([o.view_arrival_error for o in rows]))),
            )
        )
    return figures
