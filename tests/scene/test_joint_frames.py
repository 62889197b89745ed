"""The fast joint update draws the robots exactly as ViserUrdf.update_cfg would."""

from __future__ import annotations

import numpy as np
import pytest
import viser
import yourdfpy
from viser import transforms as tf
from viser.extras import ViserUrdf

from app.kinematics import load_cell_description
from app.scene.joint_frames import frame_name, joint_frames_for
from app.scene.robot_views import RobotView

DESCRIPTION = load_cell_description()


@pytest.fixture(scope="module")
def server():
    running = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield running
    running.stop()


@pytest.mark.parametrize(
    ("name", "urdf", "link"),
    [
        ("fr", DESCRIPTION.fr_urdf, "camera"),
        ("gr", DESCRIPTION.gr_urdf, "tool"),
    ],
)
def test_fast_update_matches_yourdfpy(server: viser.ViserServer, name: str, urdf, link: str) -> None:
    view = RobotView(server, f"test_{name}", urdf, DESCRIPTION.fr_base)
    assert view.fast
    rng = np.random.default_rng(3)
    lower, upper = (np.array(b) for b in zip(*view._view.get_actuated_joint_limits().values(), strict=True))
    for _ in range(5):
        q = rng.uniform(lower, upper)
        assert view.update(q)
        view.urdf.update_cfg(q)  # the reference: yourdfpy's own forward kinematics
        for joint_name, frame in zip(view.urdf.joint_map, view._view._joint_frames, strict=True):
            joint = view.urdf.joint_map[joint_name]
            expected = view.urdf.get_transform(joint.child, joint.parent)
            drawn = tf.SO3(np.asarray(frame.wxyz)).as_matrix()
            np.testing.assert_allclose(drawn, expected[:3, :3], atol=1e-9)
            np.testing.assert_allclose(frame.position, expected[:3, 3], atol=1e-9)
        np.testing.assert_allclose(
            view.world_transform(link),
            view.world_from_base @ view.urdf.get_transform(link),
            atol=1e-9,
        )


def test_frames_are_found_by_their_viser_names(server: viser.ViserServer) -> None:
    view = RobotView(server, "test_names", DESCRIPTION.fr_urdf, DESCRIPTION.fr_base)
    frames = joint_frames_for(server, view.root, view.urdf)
    assert frames is not None
    found = [
        server.scene.get_handle_by_name(frame_name(view.root, view.urdf, j.child))
        for j in view.urdf.joint_map.values()
    ]
    assert found == view._view._joint_frames  # the very handles ViserUrdf moves
    assert joint_frames_for(server, "/nowhere", view.urdf) is None  # not drawn there


def test_a_robot_with_collision_frames_too_keeps_update_cfg(server: viser.ViserServer) -> None:
    urdf = yourdfpy.URDF.load(
        str(DESCRIPTION.fr_urdf),
        build_scene_graph=True,
        build_collision_scene_graph=True,
        load_meshes=True,
        load_collision_meshes=True,
    )
    ViserUrdf(server, urdf, root_node_name="/test_collision", load_collision_meshes=True)
    assert joint_frames_for(server, "/test_collision", urdf) is None  # a second set of frames
