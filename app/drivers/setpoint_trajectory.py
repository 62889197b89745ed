"""The setpoints an RSI driver sends: one jerk-limited trajectory, sampled every RSI cycle.

A KR C4 takes every answer's correction as its next interpolation point and monitors the
acceleration and the following error of the axes (KUKA.RobotSensorInterface manual), so
consecutive setpoints must form a smooth curve whatever the control loop's rate and timing.
Each answer is the next sample of an online trajectory computed by Ruckig (Berscheid and
Kröger, "Jerk-limited Real-time Trajectory Generation with Arbitrary Target States", RSS
2021), the generator MoveIt 2 and libfranka use, from the current setpoint state (position,
velocity, acceleration) toward:

- **tracking**: a reference moving at constant velocity, the loop's latest command
  extrapolated at its velocity. Ruckig plans to reach a *fixed* state, and chasing a moving
  one with it overshoots and lags (measured: 70 % over the speed, 11 mm behind after 2 s at
  300 mm/s), so the plan is made in the reference's frame, where the target is fixed: from
  the setpoint's position, velocity and acceleration relative to the reference to (0, 0, 0),
  with the velocity limits shifted by the reference's velocity. At constant input the
  setpoints then move at exactly the commanded speed, on the command, with no stair between
  the loop's ticks, and every change of command is a jerk-limited transition;
- **stopping**: standstill (Ruckig's velocity interface toward zero velocity), within the
  acceleration and jerk limits: a ramp, never a step.

All values are in RSI units per axis, degrees or millimetres, and their time derivatives.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import ruckig

_REST_VELOCITY = 1e-9  # [deg/s] or [mm/s]: at rest below this, with no acceleration either
_REST_ACCELERATION = 1e-6  # [deg/s²] or [mm/s²]
_REFERENCE_SPEED_SHARE = 0.98  # of the velocity limit a reference may move at (a margin to catch it)


class SetpointTrajectory:
    """The setpoint state of one robot's axes and the generator that advances it a cycle.

    ``cycle_s`` is the RSI cycle [s]; ``max_velocity`` / ``max_acceleration`` / ``max_jerk``
    the per-axis limits [deg/s, mm/s] and their derivatives; ``lower`` / ``upper`` the axis
    range the setpoints never leave (a last-resort clip, counted in :attr:`clipped`).
    """

    def __init__(
        self,
        cycle_s: float,
        max_velocity: np.ndarray,
        max_acceleration: np.ndarray,
        max_jerk: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
    ) -> None:
        limits = [np.asarray(v, dtype=float) for v in (max_velocity, max_acceleration, max_jerk)]
        dof = limits[0].shape[0]
        if any(v.shape != (dof,) or not np.all(np.isfinite(v)) or np.any(v <= 0.0) for v in limits):
            raise ValueError("velocity, acceleration and jerk limits need one positive number per axis")
        self.dof = dof
        self.cycle_s = float(cycle_s)
        self.max_velocity, self.max_acceleration, self.max_jerk = limits
        self.lower = np.asarray(lower, dtype=float)
        self.upper = np.asarray(upper, dtype=float)
        # None once released (a closed driver); every use comes before that.
        self._generator: Any = ruckig.Ruckig(dof, self.cycle_s)
        self._input: Any = ruckig.InputParameter(dof)
        self._output: Any = ruckig.OutputParameter(dof)
        self._input.max_velocity = self.max_velocity.tolist()
        self._input.max_acceleration = self.max_acceleration.tolist()
        self._input.max_jerk = self.max_jerk.tolist()
        self._input.target_acceleration = [0.0] * dof
        self.position = np.zeros(dof)
        self.velocity = np.zeros(dof)
        self.acceleration = np.zeros(dof)
        self.clipped = 0  # samples the range clip changed (0 unless a target was infeasible)
        self.errors = 0  # cycles Ruckig refused (the state then stops at the last setpoint)
        self.unsynchronised = 0  # cycles planned per axis after the synchronised plan failed

    def release(self) -> None:
        """Drop the generator's native objects (a closed driver; nanobind reports objects
        still alive at interpreter exit as leaks)."""
        self._generator = self._input = self._output = None

    def reset(self, position: np.ndarray) -> None:
        """Rest at ``position``: a new session's start pose."""
        self.position = np.asarray(position, dtype=float).copy()
        self.velocity = np.zeros(self.dof)
        self.acceleration = np.zeros(self.dof)

    @property
    def at_rest(self) -> bool:
        """Whether every axis stands still."""
        return bool(
            np.all(np.abs(self.velocity) < _REST_VELOCITY)
            and np.all(np.abs(self.acceleration) < _REST_ACCELERATION)
        )

    def track(self, reference_position: np.ndarray, reference_velocity: np.ndarray) -> np.ndarray:
        """Advance one cycle toward a reference now at ``reference_position`` and moving at
        ``reference_velocity`` (constant over the cycle); the new setpoint (a copy). The
        reference is clipped to the range and its speed to just under the velocity limit."""
        position = np.clip(reference_position, self.lower, self.upper)
        cap = _REFERENCE_SPEED_SHARE * self.max_velocity
        velocity = np.clip(reference_velocity, -cap, cap)
        ahead = position + velocity * self.cycle_s
        velocity = np.where((ahead <= self.lower) | (ahead >= self.upper), 0.0, velocity)
        state = self._input
        state.control_interface = ruckig.ControlInterface.Position
        state.max_velocity = (self.max_velocity - velocity).tolist()
        state.min_velocity = (-self.max_velocity - velocity).tolist()
        state.target_position = [0.0] * self.dof
        state.target_velocity = [0.0] * self.dof
        relative = self._advance(self.position - position, self.velocity - velocity)
        if relative is None:
            return self.position.copy()
        return self._settle(
            relative[0] + position + velocity * self.cycle_s, relative[1] + velocity, relative[2]
        )

    def stop(self) -> np.ndarray:
        """Advance one cycle of a ramp to standstill; the new setpoint (a copy)."""
        if self.at_rest:
            self.velocity[:] = 0.0
            self.acceleration[:] = 0.0
            return self.position.copy()
        state = self._input
        state.control_interface = ruckig.ControlInterface.Velocity
        state.max_velocity = self.max_velocity.tolist()
        state.min_velocity = (-self.max_velocity).tolist()
        state.target_velocity = [0.0] * self.dof
        step = self._advance(self.position, self.velocity)
        if step is None:
            return self.position.copy()
        return self._settle(*step)

    def stopping_distance(self) -> np.ndarray:
        """Per axis, how far a stop from the current velocity, at no acceleration, travels
        [deg] or [mm]: the deceleration ramps in and out at the jerk limit, in between it is
        the acceleration limit, so the stop lasts v/a + a/j and covers v²/2a + v·a/2j (for
        speeds that reach the acceleration limit, v ≥ a²/j)."""
        v = np.abs(self.velocity)
        return v**2 / (2.0 * self.max_acceleration) + v * self.max_acceleration / (2.0 * self.max_jerk)

    def _advance(
        self, position: np.ndarray, velocity: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """One cycle of Ruckig from (``position``, ``velocity``, the acceleration): the new
        position, velocity and acceleration, or None if it refused (never expected with
        finite inputs inside the limits: the setpoint then stays, and ``errors`` counts it).

        Ruckig's time synchronisation of the axes can fail on a state a hair from the target
        (a ``RuckigError`` "error in step 2 … for t sync", seen at 1e-3° off with 86°/s²
        left to take out): that cycle is then planned again with each axis on its own
        time-optimal profile, within the same limits, and ``unsynchronised`` counts it.
        """
        state = self._input
        state.current_position = position.tolist()
        state.current_velocity = velocity.tolist()
        state.current_acceleration = self.acceleration.tolist()
        result = self._update()
        if result not in (ruckig.Result.Working, ruckig.Result.Finished):
            state.synchronization = ruckig.Synchronization.No
            try:
                result = self._update()
            finally:
                state.synchronization = ruckig.Synchronization.Time
            if result in (ruckig.Result.Working, ruckig.Result.Finished):
                self.unsynchronised += 1
        if result not in (ruckig.Result.Working, ruckig.Result.Finished):
            self.errors += 1
            self.velocity[:] = 0.0
            self.acceleration[:] = 0.0
            return None
        output = self._output
        return (
            np.array(output.new_position),
            np.array(output.new_velocity),
            np.array(output.new_acceleration),
        )

    def _update(self) -> Any:
        """Ruckig's result for the input as set; an exception of Ruckig's is an error result
        (it must never end the thread that answers the robot)."""
        try:
            return self._generator.update(self._input, self._output)
        except (RuntimeError, ruckig.RuckigError):
            return ruckig.Result.Error

    def _settle(self, position: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray) -> np.ndarray:
        """Take the new state, clipped to the range (an axis at its end stops there)."""
        clipped = np.clip(position, self.lower, self.upper)
        at_edge = clipped != position
        if at_edge.any():
            self.clipped += 1
            velocity = np.where(at_edge, 0.0, velocity)
            acceleration = np.where(at_edge, 0.0, acceleration)
        self.position, self.velocity, self.acceleration = clipped, velocity, acceleration
        return self.position.copy()
