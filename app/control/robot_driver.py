"""The driver interface between the controllers and a robot, real or simulated.

Like KUKA RSI or a ros2_control position interface: each cycle the controller reads the
joint state and commands joint positions for the next cycle. A real robot interface
implements :class:`RobotDriver`; :class:`app.control.simulated_servo.SimulatedServo`
is the default.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class RobotDriver(Protocol):
    """A robot that takes a joint position command every control cycle."""

    def read_positions(self) -> np.ndarray:
        """Measured joint positions [rad] or [m] (a copy)."""
        ...

    def command_positions(self, q: np.ndarray) -> None:
        """Joint positions to reach by the next cycle."""
        ...

    def hold(self) -> None:
        """Stop where the robot is: command the measured positions."""
        ...
