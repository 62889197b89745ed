"""The state says where the tool point falls in the calibrated camera's image
(``camera.tool_pixel``), so that any client can draw it over the video: checked against the
camera frame's pose from an independent forward kinematics (yourdfpy) and the pinhole
projection written out here."""

from __future__ import annotations

import numpy as np
import pytest
from support.app_client import app_client
from support.independent_geometry import link_pose, tool_ends

from app.kinematics.camera_calibration import load_camera_calibration
from app.kinematics.cell_description import load_cell_description


def _joint_names(path) -> list[str]:
    import yourdfpy

    return list(
        yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False).actuated_joint_names
    )


@pytest.fixture(scope="module")
def state(tmp_path_factory: pytest.TempPathFactory) -> dict:
    with app_client(tmp_path_factory.mktemp("overlay"), logged_in="bearer", control_process=False) as client:
        return client.get("/api/state").json()


def test_the_tool_pixel_is_the_tool_point_seen_through_the_calibrated_camera(state) -> None:
    description = load_cell_description()
    fr = dict(zip(_joint_names(description.fr_urdf), state["fr"]["q"], strict=True))
    gr = dict(zip(_joint_names(description.gr_urdf), state["gr"]["q"], strict=True))
    camera = link_pose("floor_robot", "camera", fr)
    _, tool_point = tool_ends(state["tool"], gr)
    # The pinhole, by hand: the tool point in the camera frame (x right, y down, z ahead).
    x, y, z = camera[:3, :3].T @ (tool_point - camera[:3, 3])
    k = load_camera_calibration().camera_matrix
    expected = (k[0, 0] * x / z + k[0, 2], k[1, 1] * y / z + k[1, 2])
    assert state["camera"]["tool_pixel"] == pytest.approx(expected, abs=0.5)
    assert (state["camera"]["width"], state["camera"]["height"]) == (640, 480)


def test_the_camera_points_at_the_tool_so_it_is_near_the_image_centre(state) -> None:
    u, v = state["camera"]["tool_pixel"]
    fx = load_camera_calibration().camera_matrix[0, 0]
    off = np.hypot(u - 320.0, v - 240.0)
    assert off <= fx * np.tan(np.radians(state["pointing_error_deg"])) + 1.0
