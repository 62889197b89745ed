"""The operator study's loop: every visit under Algorithm 1, for one learner at a time.

Per visit: the GR stops at the visit's point (:class:`~app.experiments.zoom_plant.ZoomPlant`;
the camera has converged to the memory's zoom on the way), the operator looks for
``look_time`` seconds, and the *zoom error on arrival* is |measured − preferred|. If it
exceeds their tolerance they correct (one *intervention*): the real
:class:`~app.loop.learning_camera.LearningCamera` runs tick by tick while they push the
zoom axis, training the memory, until they are satisfied or give up; the *time spent
correcting* runs from the first push to the end of the episode.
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
    corrected: bool  # an intervention
    correcting_time: float  # [s]
    gave_up: bool  # pushed for give_up_time without getting there


@dataclass(frozen=True)
class SessionFigures:
    """One session of a learner, averaged over the operators."""

    session: int
    interventions: float  # correction episodes per operator
    correcting_time: float  # [s] per operator
    arrival_error: float  # [m] mean over all visits
    gave_up: int  # episodes abandoned, all operators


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
        outcomes.append(VisitOutcome(visit.session, visit.operator, error, corrected, time, gave_up))
        if on_visit is not None:
            on_visit()
    return outcomes


def session_figures(outcomes: Sequence[VisitOutcome], operators: int) -> list[SessionFigures]:
    """Per-session figures, averaged over the operators."""
    figures = []
    for session in sorted({o.session for o in outcomes}):
        rows = [o for o in outcomes if o.session == session]
        figures.append(
            SessionFigures(
                session=session,
                interventions=sum(o.corrected for o in rows) / operators,
                correcting_time=sum(o.correcting_time for o in rows) / operators,
                arrival_error=float(np.mean([o.arrival_error for o in rows])),
                gave_up=sum(o.gave_up for o in rows),
            )
        )
    return figures
