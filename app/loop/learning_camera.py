"""The learning camera platform controller: the paper's Algorithm 1 over the cell.

Per tick::

    p = GetRobotState()                        # the GR target point (tool by default)
    zoomDist = policy.Calc(p)                  # nominal + learned offset, eqs. (3)-(4)
    j = GetJoystick()
    desiredDist = zoomDist + j·maxChange
    err = desiredDist − zoomDist
    if |err| > errThreshold: policy.Train(p, err)
    CameraCtrl(p, zoomDist)                    # section 2.3

``zoomDist`` and ``desiredDist`` are held within the zoom limits, so the memory is never
taught a distance the camera may not take. The GR jogs from the other joystick axes.

Two rates. The camera control and ``policy.Calc`` run every control tick (100–250 Hz),
so the zoom follows the memory as the tool moves. The correction branch (lines 4–9)
runs every ``train_every``-th tick, the *policy tick* (10 Hz by default). The reason is
Table 1: a unit is added only for |err| > e_min = 8 mm, and err = j·maxChange, so
maxChange must exceed 8 mm per training step; at 100 Hz that would let the learned zoom
run at 0.8 m/s and more, far ahead of a camera capped at 0.25 m/s, and the operator
would overshoot. At 10 Hz, maxChange = 20 mm is a 0.2 m/s correction the camera can
follow. The paper ran Algorithm 1 as one Matlab loop; we keep its arithmetic per policy
tick exactly.

This class is clock-free: the service's loop steps it in real time, the experiments in
simulated time, with the same code.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.control.cell_controller import CellController, CellStep
from app.learning import PreferenceMemory
from app.loop.joystick import JoystickInput


@dataclass(frozen=True)
class ZoomParameters:
    """Algorithm 1's parameters, lengths in metres."""

    nominal: float = 1.0  # zoom distance of an empty memory
    minimum: float = 0.4  # shortest commanded zoom
    maximum: float = 1.8  # longest commanded zoom
    max_change: float = 0.02  # maxChange: desiredDist − zoomDist at full deflection [m]
    err_threshold: float = 0.002  # errThreshold [m]: |j| ≤ 0.1 is not learned (a dead band)
    train_every: int = 10  # control ticks per policy tick

    def __post_init__(self) -> None:
        if not 0.0 < self.minimum <= self.nominal <= self.maximum:
            raise ValueError("zoom limits must satisfy 0 < minimum <= nominal <= maximum")
        if not self.max_change > 0.0 or self.err_threshold < 0.0:
            raise ValueError("max_change must be > 0 and err_threshold >= 0")
        if self.train_every < 1:
            raise ValueError("train_every must be >= 1")


@dataclass(frozen=True)
class TickReport:
    """What one tick of Algorithm 1 did."""

    cell: CellStep
    position: np.ndarray  # p [m], the learning input
    learned_offset: float  # policy.Calc(p) − nominal, before this tick's training [m]
    commanded: float  # zoomDist [m], what the camera controller was given
    desired: float  # desiredDist [m]
    trained: bool  # whether policy.Train ran this tick
    error: float  # err [m] (0 between policy ticks)
    policy_tick: bool  # whether this was a policy tick


class LearningCamera:
    """Algorithm 1: memory lookup, operator correction, training, camera control."""

    def __init__(
        self,
        controller: CellController,
        memory: PreferenceMemory,
        zoom: ZoomParameters | None = None,
    ) -> None:
        self.controller = controller
        self.memory = memory
        self.zoom = zoom or ZoomParameters()
        self.ticks = 0

    def tick(
        self,
        joystick: JoystickInput,
        operator: str,
        tool: str,
        *,
        move: bool = True,
        learn: bool = True,
    ) -> TickReport:
        """One control tick. ``move`` False halts both robots; ``learn`` False trains nothing."""
        zoom = self.zoom
        policy_tick = self.ticks % zoom.train_every == 0
        self.ticks += 1
        configuration = self.controller.read_state()
        p = configuration.frame_position(self.controller.camera.target_frame)
        offset = self.memory.calc(operator, tool, p)
        zoom_dist = min(max(zoom.nominal + offset, zoom.minimum), zoom.maximum)
        desired, error, trained = zoom_dist, 0.0, False
        if policy_tick:
            wanted = zoom_dist + joystick.zoom * zoom.max_change
            desired = min(max(wanted, zoom.minimum), zoom.maximum)
            error = desired - zoom_dist
            trained = learn and abs(error) > zoom.err_threshold
        if trained:
            self.memory.train(operator, tool, p, error)
        step = self.controller.step(
            np.asarray(joystick.gr_axes()), zoom_dist, move_gr=move, move_fr=move,
            configuration=configuration,
        )
        return TickReport(step, p, offset, zoom_dist, desired, trained, error, policy_tick)
