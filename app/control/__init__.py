"""Active camera control of the FR, GR teleoperation, limits and collision levels."""

from app.control.camera_controller import CameraCommand, CameraController
from app.control.camera_parameters import CameraControlParameters
from app.control.cell_controller import CellController, CellStep
from app.control.errors import ControlError
from app.control.gantry_jog import GantryJog, JogParameters
from app.control.robot_driver import RobotDriver

__all__ = [
    "CameraCommand",
    "CameraControlParameters",
    "CameraController",
    "CellController",
    "CellStep",
    "ControlError",
    "GantryJog",
    "JogParameters",
    "RobotDriver",
]
