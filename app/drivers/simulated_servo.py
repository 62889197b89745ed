"""A simulated joint position servo: what the robot controller does with each command.

Each command is reached within one cycle (an ideal position loop), after the robot's own
protections: a step longer than ``velocity_limit · dt`` is cut to that length and the
result is clipped to the position limits. These act independently of the controllers'
limits, as a robot controller's do.
"""

from __future__ import annotations

import numpy as np

from app.kinematics.cell_model import CellModel


class SimulatedServo:
    """An ideal position-controlled robot with speed and position limits."""

    def __init__(
        self,
        lower: np.ndarray,
        upper: np.ndarray,
        velocity_limit: np.ndarray,
        dt: float,
        q0: np.ndarray,
    ) -> None:
        self.lower = np.asarray(lower, dtype=float)
        self.upper = np.asarray(upper, dtype=float)
        self.velocity_limit = np.asarray(velocity_limit, dtype=float)
        self.dt = dt  # [s] control period
        self._max_step = self.velocity_limit * dt
        self._q = np.clip(np.asarray(q0, dtype=float), self.lower, self.upper)
        self.limited_steps = 0  # commands the servo had to cut short (a controller bug if > 0)

    def read_positions(self) -> np.ndarray:
        """Joint positions now (a copy)."""
        return self._q.copy()

    def command_positions(self, q: np.ndarray, velocity: np.ndarray | None = None) -> None:
        """Move toward ``q`` for one cycle, within speed and position limits (an ideal
        position loop has no use for ``velocity``)."""
        q = np.asarray(q, dtype=float)
        if q.shape != self._q.shape or not np.isfinite(q).all():
            raise ValueError(f"joint command must be {self._q.shape[0]} finite numbers")
        step = q - self._q
        if (np.abs(step) > self._max_step + 1e-12).any():
            self.limited_steps += 1
            step = np.minimum(np.maximum(step, -self._max_step), self._max_step)
        self._q = np.minimum(np.maximum(self._q + step, self.lower), self.upper)

    def hold(self) -> None:
        """Stay where it is."""

    @property
    def fault(self) -> str | None:
        """A simulated robot has no link to lose."""
        return None

    def clear_fault(self) -> bool:
        """Nothing to clear."""
        return True

    def wait_ready(self, timeout: float) -> str | None:
        """A simulated robot is ready at once."""
        return None

    def close(self) -> bool:
        """Nothing to release: it stops where it is."""
        return True

    def link_status(self) -> dict:
        """A simulated robot is always connected."""
        return {"driver": "sim", "connected": True}

    def set_positions(self, q: np.ndarray) -> None:
        """Place the simulated robot at ``q`` (setting up a scene, never in control)."""
        self._q = np.clip(np.asarray(q, dtype=float), self.lower, self.upper)


def simulated_drivers(
    cell: CellModel,
    dt: float,
    start: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[SimulatedServo, SimulatedServo]:
    """Simulated FR and GR servos, at rest at ``start`` (the FR's and the GR's joint
    positions) or else at the cell's ready and home poses."""
    q = cell.neutral()
    if start is not None:
        for robot, q_robot in zip((cell.fr, cell.gr), start, strict=True):
            q_robot = np.asarray(q_robot, dtype=float)
            if q_robot.shape != (robot.dof,) or not np.all(np.isfinite(q_robot)):
                raise ValueError(f"a start pose of {robot.dof} finite joint positions is needed")
            q[robot.q_slice] = np.clip(q_robot, robot.lower, robot.upper)
    fr, gr = (
        SimulatedServo(r.lower, r.upper, r.velocity_limit, dt, q[r.q_slice]) for r in (cell.fr, cell.gr)
    )
    return fr, gr
