"""The camera's calibration (ROS camera_info YAML) and where world points fall in its image."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from app.kinematics import KinematicsError
from app.kinematics.camera_calibration import CALIBRATION_FILE, load_camera_calibration

CAMERA_AT = np.array([1.0, 2.0, 1.5])  # [m]
# The FR's camera frame looking along world +x, image right = world −y, image down = world −z.
LOOKING_ALONG_X = np.column_stack(([0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]))


def _at(dx: float, dy: float, dz: float) -> np.ndarray:
    """A world point [m] offset from the camera by (dx, dy, dz)."""
    return CAMERA_AT + np.array([dx, dy, dz])


def _calibration_file(tmp_path: Path, **changes) -> Path:
    data = yaml.safe_load(CALIBRATION_FILE.read_text())
    for key, value in changes.items():
        if value is None:
            data.pop(key)
        else:
            data[key] = value
    path = tmp_path / "camera_info.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_the_packaged_calibration_is_the_nominal_60_degree_camera() -> None:
    camera = load_camera_calibration()
    assert (camera.width, camera.height) == (640, 480)
    fx = camera.camera_matrix[0, 0]
    assert 2 * math.degrees(math.atan(320.0 / fx)) == pytest.approx(60.0, abs=1e-3)
    assert np.array_equal(camera.frame_from_optical, np.eye(4))


def test_a_point_on_the_optical_axis_falls_on_the_principal_point() -> None:
    camera = load_camera_calibration()
    pixel = camera.pixel(LOOKING_ALONG_X, CAMERA_AT, _at(2.0, 0.0, 0.0))
    assert pixel == pytest.approx((320.0, 240.0))


def test_a_point_off_the_axis_falls_where_the_pinhole_puts_it() -> None:
    camera = load_camera_calibration()
    fx = camera.camera_matrix[0, 0]
    # 0.2 m to the world's −y (the image's right) and 0.1 m up, 2 m ahead.
    u, v = camera.pixel(LOOKING_ALONG_X, CAMERA_AT, _at(2.0, -0.2, 0.1))
    assert u == pytest.approx(320.0 + fx * 0.2 / 2.0) and v == pytest.approx(240.0 - fx * 0.1 / 2.0)


def test_points_behind_the_camera_or_outside_the_image_are_not_in_view() -> None:
    camera = load_camera_calibration()
    assert camera.pixel(LOOKING_ALONG_X, CAMERA_AT, _at(-2.0, 0.0, 0.0)) is None
    assert camera.pixel(LOOKING_ALONG_X, CAMERA_AT, _at(1.0, -2.0, 0.0)) is None  # 63° off


def test_radial_distortion_moves_points_outward_and_leaves_the_centre(tmp_path) -> None:
    plain = load_camera_calibration()
    barrel = load_camera_calibration(
        _calibration_file(tmp_path, distortion_coefficients={"rows": 1, "cols": 5, "data": [0.2, 0, 0, 0, 0]})
    )
    centre = _at(2.0, 0.0, 0.0)
    assert barrel.pixel(LOOKING_ALONG_X, CAMERA_AT, centre) == pytest.approx((320.0, 240.0))
    off = _at(2.0, -0.5, 0.0)  # a = 0.25: radial factor 1 + 0.2 · 0.0625
    u_plain, _ = plain.pixel(LOOKING_ALONG_X, CAMERA_AT, off)
    u_barrel, _ = barrel.pixel(LOOKING_ALONG_X, CAMERA_AT, off)
    assert u_barrel - 320.0 == pytest.approx((u_plain - 320.0) * (1 + 0.2 * 0.0625))


def test_the_mount_places_the_optical_frame_in_the_camera_frame(tmp_path) -> None:
    # Mounted turned 90° about the camera frame's z: the image's right is the frame's y.
    turned = load_camera_calibration(
        _calibration_file(tmp_path, camera_mount={"xyz": [0, 0, 0], "rpy_deg": [0, 0, 90]})
    )
    u, v = turned.pixel(LOOKING_ALONG_X, CAMERA_AT, _at(2.0, 0.0, 0.1))  # up: the frame's −y
    fx = turned.camera_matrix[0, 0]
    assert u == pytest.approx(320.0 - fx * 0.1 / 2.0) and v == pytest.approx(240.0)


@pytest.mark.parametrize(
    "changes, says",
    [
        ({"image_width": None}, "image_width"),
        ({"camera_matrix": {"rows": 2, "cols": 2, "data": [1, 0, 0, 1]}}, "3×3"),
        ({"camera_matrix": {"rows": 3, "cols": 3, "data": [float("nan")] * 9}}, "finite"),
        ({"distortion_model": "equidistant"}, "plumb_bob only"),
        ({"camera_mount": {"xyz": [0, 0], "rpy_deg": [0, 0, 0]}}, "three finite"),
        ({"image_width": 10**9}, "out of range"),
    ],
)
def test_a_calibration_that_is_not_one_is_a_clear_error(tmp_path, changes, says) -> None:
    with pytest.raises(KinematicsError, match=says):
        load_camera_calibration(_calibration_file(tmp_path, **changes))


def test_a_file_that_is_not_yaml_is_a_clear_error(tmp_path) -> None:
    path = tmp_path / "camera_info.yaml"
    path.write_text("image_width: [unclosed")
    with pytest.raises(KinematicsError, match="cannot read camera calibration"):
        load_camera_calibration(path)
