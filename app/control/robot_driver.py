"""The driver interface between the controllers and a robot, real or simulated.

Like KUKA RSI or a ros2_control position interface: each cycle the controller reads the
joint state and commands joint positions for the next cycle. Every implementation lives in
:mod:`app.drivers`: :class:`app.drivers.simulated_servo.SimulatedServo`, the default, and
the KUKA RSI drivers. A driver is answering once built; :meth:`RobotDriver.wait_ready`
waits for its robot, :meth:`RobotDriver.close` ends it.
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

    def command_positions(self, q: np.ndarray, velocity: np.ndarray | None = None) -> None:
        """Joint positions to reach by the next cycle, and the joint velocity [rad/s]/[m/s]
        the controller commands there (a driver that interpolates between cycles follows it)."""
        ...

    def hold(self) -> None:
        """Come to a controlled standstill and stay there (a real robot ramps down)."""
        ...

    # A driver may also say ``lags_commands = True``: its robot follows a command some
    # cycles late (a real robot), so the controller commands from its last command rather
    # than from the measured position (``app.control.cell_controller``). Without it, False.

    @property
    def fault(self) -> str | None:
        """Why the robot must not be moved now (a lost link, a refused command), or None."""
        ...

    def clear_fault(self) -> bool:
        """Clear a fault the operator may clear (a refused command); False if it stays."""
        ...

    def wait_ready(self, timeout: float) -> str | None:
        """Wait up to ``timeout`` [s] for the robot to take commands (a real one: its first
        packet); None once it does, else what to check."""
        ...

    def close(self) -> bool:
        """Stop the robot cleanly and release the link; whether it was told to stop (a
        real one ramps to standstill and ends its controller's program, a simulated one
        simply stops)."""
        ...

    def link_status(self) -> dict:
        """The link to the robot as the state shows it: at least ``driver`` and ``connected``."""
        ...
