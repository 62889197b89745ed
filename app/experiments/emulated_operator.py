"""The emulated operator of section 5.2: drives the GR along the course and corrects the zoom.

The operator jogs the GR at full deflection (0.25 m/s) in straight segments toward each
goal, pausing after each segment, and at the end of the teaching transitions (2, 3, 5)
corrects the zoom with :class:`~app.experiments.zoom_correction.ZoomHand` until the
measured camera distance is their preferred one: nominal + the preferred offset of the
place (B, C or A). Without ``corrects`` it never touches the zoom: the 0-state run.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from app.control.tool_course import axes_toward
from app.experiments.course import Leg, waypoints
from app.experiments.steppers import Stepper
from app.experiments.time_series import TimeSeries
from app.experiments.zoom_correction import HandParameters, ZoomHand
from app.loop.joystick import JoystickInput
from app.loop.learning_camera import TickReport

#: The preferences taught in our runs: zoom offsets [m] from the 1.0 m nominal distance.
#: Close-ups at the measurement points B and C (0.5 m), an overview at A (1.4 m): the
#: paper's pattern (−0.999 at B and C, +0.531 at A) scaled into our 0.4–1.8 m zoom limits.
PAPER_PREFERENCES: dict[str, float] = {"B": -0.5, "C": -0.5, "A": 0.4}


class CourseError(RuntimeError):
    """The GR could not follow the course (a goal out of reach)."""


@dataclass(frozen=True)
class EmulatedOperator:
    """How the emulated operator moves and corrects; lengths in metres, times in seconds."""

    preferences: Mapping[str, float] = field(default_factory=lambda: dict(PAPER_PREFERENCES))
    corrects: bool = True  # False: the 0-state experiment, no operator input at all
    nominal: float = 1.0  # [m] zoom distance of an empty memory
    speed: float = 0.25  # [m/s] GR tool speed asked for (full deflection)
    max_speed: float = 0.25  # [m/s] GR jog speed at full deflection
    segments: int = 3  # straight pieces per transition, a pause after each
    pause: float = 1.0  # [s] standing still after each segment
    arrive: float = 2.0  # [s] standing still at the goal, the camera settling
    settle: float = 1.0  # [s] standing still after a correction
    reach: float = 1e-3  # [m] a waypoint counts as reached this close
    max_leg_time: float = 30.0  # [s] per waypoint before giving up
    hand: HandParameters = field(default_factory=HandParameters)

    def run(
        self,
        stepper: Stepper,
        legs: Sequence[Leg],
        on_leg: Callable[[Leg], None] | None = None,
    ) -> TimeSeries:
        """Drive the whole course; every tick goes into the returned time series."""
        series = TimeSeries(stepper.dt)
        for leg in legs:
            self._drive(stepper, leg, series)
            if self.corrects and leg.teach:
                self._correct(stepper, leg, series)
                self._stand(stepper, leg, series, "settle", self.settle)
            if on_leg is not None:
                on_leg(leg)
        return series

    def _drive(self, stepper: Stepper, leg: Leg, series: TimeSeries) -> None:
        start = stepper.tool_position()
        points = waypoints(start, leg.goal, self.segments)
        for number, point in enumerate(points, start=1):
            for _ in range(round(self.max_leg_time / stepper.dt)):
                tool = stepper.tool_position()
                if np.linalg.norm(point - tool) < self.reach:
                    break
                axes = axes_toward(tool, point, speed=self.speed, max_speed=self.max_speed)
                x, y, z, yaw = axes.tolist()
                joystick = JoystickInput(x, y, z, yaw, deadman=True)
                series.append(leg.transition, "move", 0.0, stepper.tick(joystick))
            else:
                raise CourseError(f"transition {leg.transition}: the GR did not reach {point}")
            self._stand(stepper, leg, series, "pause", self.arrive if number == len(points) else self.pause)

    def _stand(self, stepper: Stepper, leg: Leg, series: TimeSeries, phase: str, time: float) -> None:
        for _ in range(round(time / stepper.dt)):
            series.append(leg.transition, phase, 0.0, stepper.tick(JoystickInput()))

    def _correct(self, stepper: Stepper, leg: Leg, series: TimeSeries) -> TickReport:
        aim = self.nominal + self.preferences[leg.place]
        hand = ZoomHand(aim, stepper.dt, self.hand)
        report = stepper.tick(JoystickInput())
        series.append(leg.transition, "correct", 0.0, report)
        while not hand.done:
            j = hand.axis(report.cell.zoom_distance)
            report = stepper.tick(JoystickInput(zoom=j, deadman=j != 0.0))
            series.append(leg.transition, "correct", j, report)
        return report
