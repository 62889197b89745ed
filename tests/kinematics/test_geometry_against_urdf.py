"""The cell model's composed placements against an independent recomputation.

Every expected pose here comes from ``tests/independent_geometry.py`` (the URDFs through
yourdfpy, ``robots/cell.toml`` through tomllib, rotations through scipy), never from
:class:`CellModel`'s helpers: the tool bodies, every URDF collision body (structure parts,
robot links, the FR's camera body, the robots' bases) and the named frames.
"""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest
from support.independent_geometry import (
    Body,
    collision_bodies,
    distance,
    link_pose,
    tool_ends,
    tools,
    urdf,
)

from app.kinematics import CellConfiguration, CellModel

CONFIGURATIONS = 200
PROBE_RADIUS = 1e-4  # [m] the "tiny sphere" of the coal checks
ROBOTS = ("floor_robot", "gantry_robot", "structure")


def random_configurations(cell: CellModel, count: int, seed: int) -> np.ndarray:
    """``count`` configurations uniform within the URDF limits, shape (count, nq)."""
    rng = np.random.default_rng(seed)
    return rng.uniform(
        cell.model.lowerPositionLimit, cell.model.upperPositionLimit, size=(count, cell.model.nq)
    )


def joints_of(cell: CellModel, q: np.ndarray) -> dict[str, dict[str, float]]:
    """Joint positions by name for each robot of the cell file (none for the structure)."""
    return {
        "floor_robot": dict(zip(cell.fr.joint_names, q[cell.fr.q_slice], strict=True)),
        "gantry_robot": dict(zip(cell.gr.joint_names, q[cell.gr.q_slice], strict=True)),
        "structure": {},
    }


def probe(position: np.ndarray) -> Body:
    """A sphere of ``PROBE_RADIUS`` at ``position`` [m]."""
    world = np.eye(4)
    world[:3, 3] = position
    return Body("probe", "probe", 0, world, coal.Sphere(PROBE_RADIUS))


def model_body(cell: CellModel, configuration: CellConfiguration, index: int) -> Body:
    """Geometry object ``index`` of the cell model at its placement in ``configuration``."""
    obj = cell.geometry.geometryObjects[index]
    return Body("cell", obj.name, 0, configuration.geometry_data.oMg[index].homogeneous, obj.geometry)


def test_every_tool_of_the_cell_file_has_a_collision_body(cell):
    assert set(cell.tool_geometry) == set(tools())
    for name, index in cell.tool_geometry.items():
        shape = cell.geometry.geometryObjects[index].geometry
        assert isinstance(shape, coal.Cylinder)
        assert shape.radius == tools()[name]["body_radius"]
        assert 2 * shape.halfLength == pytest.approx(np.linalg.norm(tools()[name]["tcp_xyz"]), abs=1e-12)


@pytest.mark.slow
def test_each_tool_cylinder_runs_from_the_changer_face_to_the_tool_point(cell):
    """For every tool and 200 random configurations: both ends on the axis, at its ends."""
    configuration = CellConfiguration(cell)
    for q in random_configurations(cell, CONFIGURATIONS, seed=17):
        configuration.update(q)
        gr_joints = joints_of(cell, q)["gantry_robot"]
        for name, index in cell.tool_geometry.items():
            face, point = tool_ends(name, gr_joints)
            pose = configuration.geometry_data.oMg[index]
            axis, centre = pose.rotation[:, 2], pose.translation
            half = cell.geometry.geometryObjects[index].geometry.halfLength
            for end, sign in ((point, 1.0), (face, -1.0)):
                along = float(axis @ (end - centre))
                off_axis = end - centre - along * axis
                assert np.linalg.norm(off_axis) <= 1e-9, f"{name}: end off the axis"
                assert along == pytest.approx(sign * half, abs=1e-9), f"{name}: not at its end"


@pytest.mark.slow
def test_coal_finds_the_tool_point_on_the_tool_body_and_a_point_beyond_it_outside(cell):
    configuration = CellConfiguration(cell)
    for q in random_configurations(cell, CONFIGURATIONS, seed=18):
        configuration.update(q)
        gr_joints = joints_of(cell, q)["gantry_robot"]
        for name, index in cell.tool_geometry.items():
            body = model_body(cell, configuration, index)
            face, point = tool_ends(name, gr_joints)
            outward = (point - face) / np.linalg.norm(point - face)
            assert distance(probe(point), body) <= 0.0, f"{name}: tool point outside its body"
            assert distance(probe(face), body) <= 0.0, f"{name}: changer face outside its body"
            beyond = distance(probe(point + 0.01 * outward), body)
            assert beyond == pytest.approx(0.01 - PROBE_RADIUS, abs=1e-6), name


def test_the_tool_body_is_where_the_tool_is_at_the_neutral_configuration(cell):
    """The case of the safety report: the vibrometer's body along the tool, not above it."""
    configuration = CellConfiguration(cell)
    q = cell.neutral()
    configuration.update(q)
    face, point = tool_ends("laser_vibrometer", joints_of(cell, q)["gantry_robot"])
    centre = configuration.geometry_data.oMg[cell.tool_geometry["laser_vibrometer"]].translation
    np.testing.assert_allclose(centre, 0.5 * (face + point), atol=1e-9)


@pytest.mark.slow
def test_every_urdf_collision_body_is_placed_as_yourdfpy_places_it(cell):
    """Structure parts, robot links, the FR's camera body and the robots' bases."""
    configuration = CellConfiguration(cell)
    tool_indices = set(cell.tool_geometry.values())
    for q in random_configurations(cell, 50, seed=19):
        configuration.update(q)
        joints = joints_of(cell, q)
        expected = {
            f"{body.link}_{body.index}": body
            for robot in ROBOTS
            for body in collision_bodies(robot, joints[robot])
        }
        found = set()
        for index, obj in enumerate(cell.geometry.geometryObjects):
            if index in tool_indices:
                continue
            body = expected[obj.name]
            np.testing.assert_allclose(
                configuration.geometry_data.oMg[index].homogeneous, body.world, atol=1e-9, err_msg=obj.name
            )
            found.add(obj.name)
        assert found == set(expected), "a URDF collision body is missing from the cell model"


def test_collision_shapes_have_the_urdf_dimensions(cell):
    tool_indices = set(cell.tool_geometry.values())
    expected = {f"{b.link}_{b.index}": b.shape for r in ROBOTS for b in collision_bodies(r)}
    for index, obj in enumerate(cell.geometry.geometryObjects):
        if index in tool_indices:
            continue
        want, got = expected[obj.name], obj.geometry
        assert type(got) is type(want), obj.name
        if isinstance(want, coal.Box):
            np.testing.assert_allclose(got.halfSide, want.halfSide, atol=1e-12)
        elif isinstance(want, coal.Cylinder):
            assert (got.radius, got.halfLength) == pytest.approx((want.radius, want.halfLength))
        else:
            assert got.radius == pytest.approx(want.radius)


@pytest.mark.slow
def test_every_link_frame_is_placed_as_yourdfpy_places_it(cell):
    """Every URDF link (bases, camera, wrist, flange, structure parts) as a pinocchio frame;
    the ``tool`` frame is the changer face moved by the selected tool's TCP."""
    configuration = CellConfiguration(cell)
    links = {robot: {link.name for link in urdf(robot).robot.links} for robot in ROBOTS}
    tool_frame = cell.model.frames[cell.tool_frame].name
    try:
        for k, q in enumerate(random_configurations(cell, 50, seed=20)):
            tool = list(tools())[k % len(tools())]
            cell.select_tool(tool)
            configuration.update(q)
            pin.updateFramePlacements(cell.model, configuration.data)
            joints = joints_of(cell, q)
            checked = 0
            for robot, names in links.items():
                for name in names:
                    pose = configuration.data.oMf[cell.frame_id(name)].homogeneous
                    expected = link_pose(robot, name, joints[robot])
                    if name == tool_frame:
                        expected = expected @ _translation(tools()[tool]["tcp_xyz"])
                    np.testing.assert_allclose(pose, expected, atol=1e-9, err_msg=name)
                    checked += 1
            assert checked == sum(len(names) for names in links.values())
    finally:
        cell.select_tool("laser_vibrometer")


def _translation(xyz) -> np.ndarray:
    matrix = np.eye(4)
    matrix[:3, 3] = xyz
    return matrix
