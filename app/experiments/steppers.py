"""What the emulated operator drives: Algorithm 1, or the plain active camera control.

Both answer the same two questions each control tick, so one course runner drives
either and the 0-state experiment (Table 2) can compare them tick by tick:

- :class:`LearningStepper`: Algorithm 1 (:class:`~app.loop.learning_camera.LearningCamera`),
  memory lookup, operator correction, training, then the cell controller.
- :class:`PlainStepper`: the active camera control of Bjerkeng et al. (2011b) alone,
  :meth:`CellController.step` at a fixed zoom distance, no memory at all.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from app.control.cell_controller import CellController
from app.loop.joystick import JoystickInput
from app.loop.learning_camera import LearningCamera, TickReport


class Stepper(Protocol):
    """One control tick of the cell under some camera policy."""

    dt: float  # [s] control period

    def tool_position(self) -> np.ndarray:
        """The GR tool point now [m], for the operator's hand on the GR jog."""
        ...

    def tick(self, joystick: JoystickInput) -> TickReport:
        """Run one tick with this joystick reading."""
        ...


class LearningStepper:
    """Algorithm 1 for one operator and tool; ``learn`` False trains nothing."""

    def __init__(self, camera: LearningCamera, operator: str, tool: str, *, learn: bool = True):
        self.camera = camera
        self.operator = operator
        self.tool = tool
        self.learn = learn
        self.dt = camera.controller.dt

    def tool_position(self) -> np.ndarray:
        """The GR tool point now [m]."""
        controller = self.camera.controller
        return controller.read_state().frame_position(controller.cell.tool_frame)

    def tick(self, joystick: JoystickInput) -> TickReport:
        """One tick of Algorithm 1."""
        return self.camera.tick(joystick, self.operator, self.tool, learn=self.learn)


class PlainStepper:
    """The camera controller alone at a fixed zoom distance [m]; the zoom axis is ignored."""

    def __init__(self, controller: CellController, zoom_distance: float) -> None:
        self.controller = controller
        self.zoom_distance = zoom_distance
        self.dt = controller.dt

    def tool_position(self) -> np.ndarray:
        """The GR tool point now [m]."""
        return self.controller.read_state().frame_position(self.controller.cell.tool_frame)

    def tick(self, joystick: JoystickInput) -> TickReport:
        """One controller step, reported as a tick of Algorithm 1 with nothing learned."""
        step = self.controller.step(np.asarray(joystick.gr_axes()), self.zoom_distance)
        return TickReport(
            step,
            step.target_position,
            0.0,
            self.zoom_distance,
            self.zoom_distance,
            False,
            0.0,
            False,
        )
