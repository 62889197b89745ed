"""Active camera control of the FR, GR teleoperation, limits, collision levels and servos."""

from app.control.camera_controller import CameraCommand, CameraController
from app.control.camera_parameters import CameraControlParameters
from app.control.cell_controller import CellController, CellStep, simulated_drivers
from app.control.errors import ControlError
from app.control.gantry_jog import GantryJog, JogParameters
from app.control.robot_driver import RobotDriver
from app.control.simulated_servo import SimulatedServo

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
    "SimulatedServo",
    "simulated_drivers",
]
