"""The camera platform's camera calibration, and where a world point falls in its image.

The calibration is ``robots/camera_info.yaml`` in ROS's ``camera_info`` YAML format (what
``camera_calibration`` writes): the image size, the camera matrix K and the plumb-bob
distortion (k1, k2, p1, p2, k3, as OpenCV's). ``camera_mount`` (not part of camera_info)
places the optical frame (x right, y down, z along the optical axis) in the FR's camera
frame. :meth:`CameraCalibration.pixel` projects a world point through the pinhole model
with that distortion, as ``cv2.projectPoints`` does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from app.kinematics.errors import KinematicsError
from app.resources import ROBOTS_DIR

CALIBRATION_FILE = ROBOTS_DIR / "camera_info.yaml"
MIN_DEPTH_M = 1e-3  # [m] a point closer to the image plane (or behind it) is not in view


@dataclass(frozen=True)
class CameraCalibration:
    """Intrinsics, distortion and mount of the camera."""

    width: int  # [px]
    height: int  # [px]
    camera_matrix: np.ndarray  # K, 3×3 [px]
    distortion: np.ndarray  # k1, k2, p1, p2, k3
    frame_from_optical: np.ndarray  # 4×4: the optical frame in the FR's camera frame

    def pixel(
        self, world_from_frame_rotation: np.ndarray, frame_position: np.ndarray, point: np.ndarray
    ) -> tuple[float, float] | None:
        """Where the world ``point`` [m] falls in the image [px] (u right, v down, from the
        top-left corner), the FR's camera frame at ``frame_position`` [m] with rotation
        ``world_from_frame_rotation``; None when it is behind the camera or outside the image."""
        in_frame = world_from_frame_rotation.T @ (np.asarray(point, dtype=float) - frame_position)
        rotation, offset = self.frame_from_optical[:3, :3], self.frame_from_optical[:3, 3]
        x, y, z = rotation.T @ (in_frame - offset)
        if z < MIN_DEPTH_M:
            return None
        a, b = x / z, y / z
        k1, k2, p1, p2, k3 = self.distortion
        r2 = a * a + b * b
        radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        a_d = a * radial + 2.0 * p1 * a * b + p2 * (r2 + 2.0 * a * a)
        b_d = b * radial + p1 * (r2 + 2.0 * b * b) + 2.0 * p2 * a * b
        k = self.camera_matrix
        u = k[0, 0] * a_d + k[0, 1] * b_d + k[0, 2]
        v = k[1, 1] * b_d + k[1, 2]
        if not (0.0 <= u < self.width and 0.0 <= v < self.height):
            return None
        return float(u), float(v)


def _matrix(data: dict[str, Any], key: str, shape: tuple[int, int]) -> np.ndarray:
    try:
        entry = data[key]
        values = np.asarray(entry["data"], dtype=float)
        rows, cols = int(entry["rows"]), int(entry["cols"])
    except (KeyError, TypeError, ValueError) as error:
        raise KinematicsError(f"camera calibration: {key} is not a rows/cols/data matrix ({error})") from None
    if (rows, cols) != shape or values.size != rows * cols or not np.all(np.isfinite(values)):
        raise KinematicsError(f"camera calibration: {key} must be {shape[0]}×{shape[1]} finite numbers")
    return values.reshape(shape)


def _mount(data: dict[str, Any]) -> np.ndarray:
    mount = data.get("camera_mount") or {"xyz": [0.0, 0.0, 0.0], "rpy_deg": [0.0, 0.0, 0.0]}
    try:
        xyz = np.asarray(mount["xyz"], dtype=float)
        roll, pitch, yaw = (math.radians(float(v)) for v in mount["rpy_deg"])
    except (KeyError, TypeError, ValueError) as error:
        raise KinematicsError(f"camera calibration: camera_mount needs xyz and rpy_deg ({error})") from None
    if xyz.shape != (3,) or not np.all(np.isfinite(xyz)) or not all(map(math.isfinite, (roll, pitch, yaw))):
        raise KinematicsError("camera calibration: camera_mount's xyz and rpy_deg are three finite numbers")
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    transform = np.eye(4)
    transform[:3, :3] = np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )  # R = Rz(yaw) Ry(pitch) Rx(roll), the URDF's rpy
    transform[:3, 3] = xyz
    return transform


def load_camera_calibration(path: Path | str | None = None) -> CameraCalibration:
    """Read a camera_info YAML file (default: the packaged ``robots/camera_info.yaml``).

    Raises:
        KinematicsError: a file that cannot be read, or is not a plumb-bob calibration.
    """
    path = Path(path) if path is not None else CALIBRATION_FILE
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as error:
        raise KinematicsError(f"cannot read camera calibration {path}: {error}") from None
    if not isinstance(data, dict):
        raise KinematicsError(f"camera calibration {path}: not a camera_info mapping")
    try:
        width, height = int(data["image_width"]), int(data["image_height"])
    except (KeyError, TypeError, ValueError):
        raise KinematicsError(f"camera calibration {path}: image_width and image_height are needed") from None
    if not (0 < width <= 16384 and 0 < height <= 16384):
        raise KinematicsError(f"camera calibration {path}: image size {width}×{height} out of range")
    model = data.get("distortion_model", "plumb_bob")
    if model != "plumb_bob":
        raise KinematicsError(f"camera calibration {path}: distortion model {model!r} (plumb_bob only)")
    camera_matrix = _matrix(data, "camera_matrix", (3, 3))
    if camera_matrix[0, 0] <= 0 or camera_matrix[1, 1] <= 0:
        raise KinematicsError(f"camera calibration {path}: the focal lengths must be positive")
    return CameraCalibration(
        width=width,
        height=height,
        camera_matrix=camera_matrix,
        distortion=_matrix(data, "distortion_coefficients", (1, 5)).ravel(),
        frame_from_optical=_mount(data),
    )
