"""The cell model built from the URDFs: dimensions, limits, frames, tools, distances."""

from __future__ import annotations

import math
import subprocess
import sys

import coal
import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

from app.kinematics import (
    CellConfiguration,
    CellModel,
    DistanceQuery,
    KinematicsError,
    load_cell_description,
)
from app.resources import ROBOTS_DIR

KR16_LIMITS_DEG = [(-185, 185), (-155, 35), (-130, 154), (-350, 350), (-130, 130), (-350, 350)]
KR16_SPEEDS_DEG = [156, 156, 156, 330, 330, 615]


def test_committed_urdfs_match_their_generator(tmp_path):
    script = ROBOTS_DIR / "generate_urdfs.py"
    code = (
        "import importlib.util, sys;"
        f"spec = importlib.util.spec_from_file_location('g', {str(script)!r});"
        "g = importlib.util.module_from_spec(spec); spec.loader.exec_module(g);"
        "[sys.stdout.write(name + '\\0' + build() + '\\0') for name, build in g.FILES.items()]"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    parts = out.stdout.split("\0")[:-1]
    for name, text in zip(parts[::2], parts[1::2], strict=True):
        assert (ROBOTS_DIR / name).read_text() == text, f"{name} is stale: run the generator"


def test_both_arms_have_the_kr16_limits_and_speeds(cell):
    for robot, arm in ((cell.fr, slice(0, 6)), (cell.gr, slice(3, 9))):
        lower = np.degrees(robot.lower[arm])
        upper = np.degrees(robot.upper[arm])
        np.testing.assert_allclose(np.c_[lower, upper], KR16_LIMITS_DEG, atol=1e-9)
        np.testing.assert_allclose(np.degrees(robot.velocity_limit[arm]), KR16_SPEEDS_DEG)


def test_kr16_wrist_centre_and_flange_at_zero_pose():
    model = pin.buildModelFromUrdf(str(ROBOTS_DIR / "floor_robot.urdf"))
    data = model.createData()
    pin.framesForwardKinematics(model, data, np.zeros(model.nq))
    wrist = data.oMf[model.getFrameId("fr_link_5")].translation
    flange = data.oMf[model.getFrameId("fr_flange")].translation
    np.testing.assert_allclose(wrist, [1.610, 0.0, 0.640], atol=1e-9)
    np.testing.assert_allclose(flange, [1.768, 0.0, 0.640], atol=1e-9)


def test_camera_frame_looks_along_flange_with_y_down_at_home():
    model = pin.buildModelFromUrdf(str(ROBOTS_DIR / "floor_robot.urdf"))
    data = model.createData()
    pin.framesForwardKinematics(model, data, np.radians([0, -90, 90, 0, 0, 0]))
    rotation = data.oMf[model.getFrameId("camera")].rotation
    np.testing.assert_allclose(rotation[:, 2], [1, 0, 0], atol=1e-12)  # optical axis forward
    np.testing.assert_allclose(rotation[:, 1], [0, 0, -1], atol=1e-12)  # image y down
    np.testing.assert_allclose(rotation[:, 0], [0, -1, 0], atol=1e-12)  # image x right


@pytest.mark.parametrize("name", ["floor_robot", "gantry_robot"])
def test_pinocchio_and_yourdfpy_agree_on_forward_kinematics(name):
    path = ROBOTS_DIR / f"{name}.urdf"
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    robot = yourdfpy.URDF.load(str(path))
    rng = np.random.default_rng(3)
    frames = ["camera"] if name == "floor_robot" else ["tool", "gr_link_5"]
    for _ in range(20):
        q = rng.uniform(model.lowerPositionLimit, model.upperPositionLimit)
        pin.framesForwardKinematics(model, data, q)
        robot.update_cfg(dict(zip(robot.actuated_joint_names, q, strict=True)))
        for frame in frames:
            expected = robot.get_transform(frame)
            np.testing.assert_allclose(data.oMf[model.getFrameId(frame)].homogeneous, expected, atol=1e-9)


def test_robots_are_placed_as_the_cell_file_says(cell):
    description = cell.description
    configuration = CellConfiguration(cell)
    pin.updateFramePlacements(cell.model, configuration.data)
    base = configuration.data.oMf[cell.frame_id("fr_base_link")]
    np.testing.assert_allclose(base.translation, description.fr_base.xyz)
    assert math.isclose(pin.rpy.matrixToRpy(base.rotation)[2], math.radians(55.0))


def test_selecting_a_tool_moves_the_tool_frame_by_its_tcp(cell):
    configuration = CellConfiguration(cell)
    try:
        positions = {}
        for name in cell.description.tools:
            cell.select_tool(name)
            configuration.update(cell.neutral())
            positions[name] = configuration.frame_position(cell.tool_frame)
        # At home the tool points along world +x: TCP lengths differ only along x.
        vib, grip = positions["laser_vibrometer"], positions["gripper"]
        np.testing.assert_allclose(vib - grip, [0.22 - 0.16, 0.0, 0.0], atol=1e-9)
    finally:
        cell.select_tool("laser_vibrometer")


def test_unknown_tool_is_refused_with_the_valid_names(cell):
    with pytest.raises(KinematicsError, match="laser_vibrometer"):
        cell.select_tool("welding_torch")


def test_configuration_refuses_wrong_shape_and_nan(cell):
    configuration = CellConfiguration(cell)
    before = configuration.q.copy()
    with pytest.raises(KinematicsError):
        configuration.update(np.zeros(3))
    bad = before.copy()
    bad[2] = np.nan
    with pytest.raises(KinematicsError):
        configuration.update(bad)
    np.testing.assert_array_equal(configuration.q, before)


def test_malformed_cell_file_is_refused(tmp_path):
    path = tmp_path / "cell.toml"
    path.write_text("[floor_robot]\nurdf = 'x.urdf'\n")
    with pytest.raises(KinematicsError, match="incomplete"):
        load_cell_description(path)


def test_near_pairs_match_coal_over_all_pairs(cell):
    """The bounding-sphere cull never drops a pair that coal finds within the cut-off."""
    query = DistanceQuery(cell)
    configuration = CellConfiguration(cell)
    rng = np.random.default_rng(7)
    cutoff = 0.5
    groups = tuple(cell.pairs)
    for _ in range(25):
        q = cell.neutral()
        q[cell.fr.q_slice] += rng.uniform(-0.6, 0.6, 6)
        q[cell.gr.q_slice] += rng.uniform(-0.4, 0.4, 9)
        q = np.clip(q, cell.model.lowerPositionLimit, cell.model.upperPositionLimit)
        configuration.update(q)
        found = {(p.a, p.b): p.distance for p in query.near_pairs(configuration, groups, cutoff)}
        expected = {}
        for group in groups:
            for _, i, j in cell.pairs[group]:
                a, b = cell.geometry.geometryObjects[i], cell.geometry.geometryObjects[j]
                pose_a, pose_b = (configuration.geometry_data.oMg[k] for k in (i, j))
                result = coal.distance(
                    a.geometry,
                    coal.Transform3s(pose_a.rotation, pose_a.translation),
                    b.geometry,
                    coal.Transform3s(pose_b.rotation, pose_b.translation),
                    coal.DistanceRequest(),
                    coal.DistanceResult(),
                )
                if result < cutoff:
                    expected[(a.name, b.name)] = result
        assert found.keys() == expected.keys()
        for key, distance in expected.items():
            assert found[key] == pytest.approx(distance, abs=1e-5)  # GJK tolerance


def test_proximity_normal_opens_the_gap(cell):
    query = DistanceQuery(cell)
    configuration = CellConfiguration(cell)
    near = query.near_pairs(configuration, ("fr-gr", "fr-structure", "gr-structure"), 2.0)
    assert near, "expected pairs within 2 m in the start pose"
    for pair in near[:10]:
        gap = pair.point_a - pair.point_b
        if pair.distance > 1e-3:
            np.testing.assert_allclose(pair.normal, gap / np.linalg.norm(gap), atol=1e-6)


def test_cell_model_can_be_built_twice_independently():
    first = CellModel(load_cell_description())
    second = CellModel(load_cell_description())
    first.select_tool("gripper")
    assert second.tool_name == "laser_vibrometer"
