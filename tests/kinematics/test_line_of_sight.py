"""The line of sight from the FR's camera to the GR's tool point, checked independently.

The reference here shares no code with :class:`LineOfSightQuery`: the camera frame and the
tool point come from yourdfpy's forward kinematics of the URDFs, the bodies are coal shapes
built from the URDFs' ``<collision>`` elements (``independent_geometry``), and the capsule
is replaced by 1 cm spheres every 2 mm along the segment. A sphere-swept segment sampled at
spacing h is at most h/2 nearer to a body than the samples, never farther.
"""

from __future__ import annotations

import math

import coal
import numpy as np
import pytest
from support.independent_geometry import collision_bodies, link_pose, tool_ends

from app.kinematics import CellConfiguration, CellModel
from app.kinematics.line_of_sight import (
    CAMERA_ASPECT,
    CAMERA_HFOV_DEG,
    LOS_RADIUS_M,
    LOS_START_M,
    LineOfSightQuery,
    in_field_of_view,
)

SPACING = 0.002  # [m] between the reference's spheres
TOOL = "laser_vibrometer"
EPA_TOLERANCE = 1e-3  # [m] EPA approximates depths between curved shapes by polytopes


def joints(cell: CellModel, q: np.ndarray, robot) -> dict[str, float]:
    """One robot's joints of the cell configuration ``q``, by name."""
    return dict(zip(robot.joint_names, q[robot.q_slice], strict=True))


def reference(cell: CellModel, q: np.ndarray) -> tuple[float, dict[str, float], bool]:
    """Sampled clearance [m], least distance per link [m], and whether the tool is in view."""
    camera = link_pose("floor_robot", "camera", joints(cell, q, cell.fr))
    gr = joints(cell, q, cell.gr)
    _, tool_point = tool_ends(TOOL, gr)
    start = camera[:3, 3] + LOS_START_M * camera[:3, 2]
    count = int(np.ceil(np.linalg.norm(tool_point - start) / SPACING)) + 1
    sphere = coal.Sphere(LOS_RADIUS_M)
    by_link: dict[str, float] = {}
    for body in collision_bodies("gantry_robot", gr) + collision_bodies("structure"):
        least = math.inf
        for point in np.linspace(start, tool_point, count):
            where = coal.Transform3s(np.eye(3), point)
            least = min(
                least,
                coal.distance(
                    sphere, where, body.shape, body.transform, coal.DistanceRequest(), coal.DistanceResult()
                ),
            )
        by_link[body.link] = min(by_link.get(body.link, math.inf), least)
    local = camera[:3, :3].T @ (tool_point - camera[:3, 3])
    half = math.tan(math.radians(30.0))
    in_view = local[2] > 0 and abs(local[0]) <= local[2] * half and abs(local[1]) <= local[2] * half * 0.75
    return min(by_link.values()), by_link, bool(in_view)


def configuration(cell: CellModel, gr_a1_deg: float = 0.0, fr_a1_deg: float = 0.0) -> CellConfiguration:
    """The neutral cell with the GR's A1 (and the FR's A1) turned by the given angles."""
    cell.select_tool(TOOL)
    q = cell.neutral()
    q[cell.gr.q_slice.start + 3] = math.radians(gr_a1_deg)
    q[cell.fr.q_slice.start] += math.radians(fr_a1_deg)
    return CellConfiguration(cell, q)


@pytest.mark.parametrize("gr_a1_deg", [0.0, 30.0, 105.0, 135.0, 165.0, -120.0])
def test_clearance_and_blockers_match_a_sampled_segment(cell, gr_a1_deg):
    config = configuration(cell, gr_a1_deg)
    sight = LineOfSightQuery(cell).measure(config, cutoff=10.0)
    expected, by_link, in_view = reference(cell, np.array(config.q))
    if expected > 0.0:  # apart: the capsule is at most h/2 nearer than the samples
        assert expected - SPACING / 2 - 1e-6 <= sight.clearance <= expected + 1e-6
    else:  # through a body: at least as deep as the deepest sample (up to EPA's polytope error)
        assert sight.clearance <= expected + EPA_TOLERANCE
    assert sight.in_view == in_view
    surely = {link for link, d in by_link.items() if d <= 0.0}
    maybe = {link for link, d in by_link.items() if d <= SPACING / 2}
    assert surely <= set(sight.blockers) <= maybe
    if abs(expected) > SPACING / 2:  # else the sampling cannot tell
        assert sight.visible == (in_view and expected > 0.0)


def test_the_tool_seen_from_the_front_is_visible(cell):
    sight = LineOfSightQuery(cell).measure(configuration(cell, 0.0))
    assert sight.in_view and sight.visible
    assert sight.clearance > 0.1
    assert sight.blockers == ()


def test_the_tool_behind_its_own_arm_is_blocked(cell):
    """A1 at 135°: the tool points away from the camera, the arm is in between."""
    sight = LineOfSightQuery(cell).measure(configuration(cell, 135.0))
    assert not sight.visible
    assert sight.clearance < 0.0
    assert {"tool_changer", "gr_link_3"} <= set(sight.blockers)
    assert not any(name.startswith("tool_") and name != "tool_changer" for name in sight.blockers)


def test_a_camera_turned_away_does_not_see_a_clear_line(cell):
    sight = LineOfSightQuery(cell).measure(configuration(cell, 0.0, fr_a1_deg=90.0))
    _, _, in_view = reference(cell, np.array(configuration(cell, 0.0, fr_a1_deg=90.0).q))
    assert not in_view and not sight.in_view
    assert not sight.visible


def test_witness_points_and_normal_describe_the_nearest_body(cell):
    config = configuration(cell, 90.0)  # clear, but the tool changer is near the line
    sight = LineOfSightQuery(cell).measure(config)
    nearest = sight.nearest
    assert nearest is not None and nearest.distance == sight.clearance > 0.0
    gap = nearest.point_sight - nearest.point_body
    assert np.linalg.norm(gap) == pytest.approx(nearest.distance, abs=1e-6)
    assert np.allclose(nearest.normal, gap / np.linalg.norm(gap), atol=1e-6)
    # The witness on the capsule lies 1 cm off the segment, at the fraction reported.
    on_axis = sight.start + nearest.fraction * (sight.end - sight.start)
    assert np.linalg.norm(nearest.point_sight - on_axis) == pytest.approx(LOS_RADIUS_M, abs=1e-6)


def test_the_cutoff_caps_the_clearance_and_measures_nothing_beyond(cell):
    config = configuration(cell, 0.0)
    far = LineOfSightQuery(cell).measure(config, cutoff=10.0)
    capped = LineOfSightQuery(cell).measure(config, cutoff=0.05)
    assert far.clearance > 0.05
    assert capped.clearance == 0.05 and capped.contacts == ()


def test_field_of_view_is_the_scenes_60_degree_4_by_3_view():
    from app.scene.camera_view import CAMERA_ASPECT as SCENE_ASPECT
    from app.scene.camera_view import CAMERA_HFOV_DEG as SCENE_HFOV

    assert (CAMERA_HFOV_DEG, CAMERA_ASPECT) == (SCENE_HFOV, SCENE_ASPECT)
    vertical_half = math.atan(math.tan(math.radians(30.0)) * 0.75)  # 23.4°

    def at(horizontal: float, vertical: float, depth: float = 1.0) -> np.ndarray:
        return np.array([math.tan(horizontal) * depth, math.tan(vertical) * depth, depth])

    assert in_field_of_view(at(math.radians(29.5), 0.0))
    assert not in_field_of_view(at(math.radians(30.5), 0.0))
    assert in_field_of_view(at(0.0, vertical_half - 0.01))
    assert not in_field_of_view(at(0.0, vertical_half + 0.01))
    assert not in_field_of_view(np.array([0.0, 0.0, -1.0]))  # behind the camera
    assert not in_field_of_view(np.array([0.0, 0.0, 0.0]))


def test_one_query_stepped_through_many_poses_measures_as_a_fresh_one(cell):
    """The static bodies' cull is kept while the segment moves little: stepping one query
    through a sweep (small steps, then jumps) must give what a fresh query gives."""
    kept = LineOfSightQuery(cell)
    angles = [*np.arange(-180.0, 180.0, 1.5), 0.0, 135.0, -90.0, 170.0]
    for k, gr_a1 in enumerate(angles):
        config = configuration(cell, gr_a1, fr_a1_deg=10.0 * math.sin(k / 7.0))
        ours = kept.measure(config, cutoff=0.3)
        fresh = LineOfSightQuery(cell).measure(config, cutoff=0.3)
        assert ours.clearance == fresh.clearance, gr_a1
        assert ours.blockers == fresh.blockers
        assert [c.body for c in ours.contacts] == [c.body for c in fresh.contacts]
