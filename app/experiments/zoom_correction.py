"""An operator's hand on the zoom axis: push until the picture is right, let go, look again.

What a person does with a rate joystick over a camera that lags: push toward the wanted
distance until the *measured* distance reaches it, release, wait for the camera to
settle, and nudge again more gently if it settled too far off. In Algorithm 1 the
learned zoom moves at j·maxChange per policy tick (0.2 m/s at full deflection) and the
camera follows it about k₀⁻¹ ≈ 0.17 s behind, so the first push overshoots by a few
centimetres; the nudges take that back.

The hand is a small state machine fed the measured distance every control tick; it
returns the zoom axis j ∈ [−1, 1] and says when it is done (satisfied or given up).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class HandParameters:
    """How the operator corrects; lengths in metres, times in seconds."""

    first_deflection: float = 1.0  # |j| of the first push (full deflection)
    nudge_deflection: float = 0.2  # |j| of later pushes: 4 mm per policy tick
    satisfied: float = 0.01  # [m] done when the settled distance is this close
    settle_time: float = 0.6  # [s] wait after letting go before judging again
    give_up_time: float = 12.0  # [s] of pushing after which the operator stops trying

    def __post_init__(self) -> None:
        if not (0.0 < self.nudge_deflection <= 1.0 and 0.0 < self.first_deflection <= 1.0):
            raise ValueError("deflections must be within (0, 1]")
        if not (self.satisfied > 0.0 and self.settle_time >= 0.0 and self.give_up_time > 0.0):
            raise ValueError("satisfied and give_up_time must be > 0, settle_time >= 0")


class ZoomHand:
    """One correction episode toward ``aim`` [m], stepped once per control tick of ``dt`` [s]."""

    def __init__(self, aim: float, dt: float, parameters: HandParameters | None = None) -> None:
        self.aim = aim  # [m] the distance the operator wants to see
        self.dt = dt
        self.parameters = parameters or HandParameters()
        self.pushing_time = 0.0  # [s] with the stick deflected
        self.pushes = 0
        self.done = False
        self.satisfied = False
        self._direction = 0.0  # sign of the current push, 0 while waiting
        self._deflection = self.parameters.first_deflection
        self._waited = 0.0  # [s] since letting go

    def axis(self, measured: float) -> float:
        """The zoom axis for this tick, given the measured distance [m]; 0 once done."""
        p = self.parameters
        if self.done:
            return 0.0
        error = self.aim - measured  # > 0: too close, push toward "farther" (+)
        if self._direction != 0.0:
            if self._direction * error <= 0.0:  # reached (or passed) the aim: let go
                self._direction, self._waited = 0.0, 0.0
            elif self.pushing_time >= p.give_up_time:
                self.done = True
                return 0.0
            else:
                self.pushing_time += self.dt
                return self._direction * self._deflection
        if self.pushes and self._waited < p.settle_time:
            self._waited += self.dt
            return 0.0
        if abs(error) <= p.satisfied:
            self.done = self.satisfied = True
            return 0.0
        if self.pushes:
            self._deflection = p.nudge_deflection
        self._direction = 1.0 if error > 0.0 else -1.0
        self.pushes += 1
        self.pushing_time += self.dt
        return self._direction * self._deflection
