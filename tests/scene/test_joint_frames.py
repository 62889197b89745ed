"""The fast joint update draws the robots exactly as ViserUrdf.update_cfg would."""

from __future__ import annotations

import numpy as np
import pytest
import viser
from viser import transforms as tf

from app.kinematics import load_cell_description
from app.scene.robot_views import RobotView

DESCRIPTION = load_cell_description()


@pytest.fixture(scope="module")
def server():
    running = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield running
    running.stop()


@pytest.mark.parametrize(("name", "urdf", "link"), [
    ("fr", DESCRIPTION.fr_urdf, "camera"),
    ("gr", DESCRIPTION.gr_urdf, "tool"),
])
def test_fast_update_matches_yourdfpy(server: viser.ViserServer, name: str, urdf, link: str) -> None:
    view = RobotView(server, f"test_{name}", urdf, DESCRIPTION.fr_base)
    assert view.fast
    rng = np.random.default_rng(3)
    lower, upper = (np.array(b) for b in zip(*view._view.get_actuated_joint_limits().values(),
                                             strict=True))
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
            view.world_transform(link), view.world_from_base @ view.urdf.get_transform(link),
            atol=1e-9,
        )
