"""The scene's parts that need no browser: field grid, colour scale, trail, camera optics."""

from __future__ import annotations

import math

import numpy as np
import pytest
import viser

from app.learning.mran import MRAN
from app.scene.camera_view import CAMERA_ASPECT, CAMERA_HFOV_DEG, frustum_scale, vertical_fov
from app.scene.colour_scale import (
    CLOSER_RGB,
    FARTHER_RGB,
    NEUTRAL_RGB,
    colour_limit,
    diverging_colours,
)
from app.scene.field_grid import FieldGrid, units_to_draw
from app.scene.field_layer import FieldPicture, box_edges
from app.scene.field_region import FieldRegion
from app.scene.tool_trail import ToolTrail

LOW, HIGH = (1.8, -0.55, 0.6), (2.05, 0.55, 1.45)


def test_grid_spans_the_work_volume() -> None:
    grid = FieldGrid(LOW, HIGH)
    assert grid.points.shape == (20 * 20 * 10, 3)
    np.testing.assert_allclose(grid.points.min(axis=0), LOW)
    np.testing.assert_allclose(grid.points.max(axis=0), HIGH)


def test_grid_refuses_an_empty_box() -> None:
    with pytest.raises(ValueError, match="low < high"):
        FieldGrid(HIGH, LOW)


def test_untaught_network_draws_no_field_point() -> None:
    sample = FieldGrid(LOW, HIGH).evaluate(MRAN(3))
    assert sample.points.shape == (0, 3)
    assert sample.peak == 0.0


def test_field_points_gather_around_a_taught_unit() -> None:
    centre = np.array([[1.9, 0.0, 1.0]])
    network = MRAN.from_units(centre, np.full((1, 3), 0.08), np.array([-0.1]))
    sample = FieldGrid(LOW, HIGH).evaluate(network)
    assert sample.points.shape[0] > 0
    assert np.all(sample.offsets < 0.0)  # the operator wanted the camera closer here
    assert np.max(np.linalg.norm(sample.points - centre, axis=1)) < 0.3
    assert sample.peak == pytest.approx(np.max(np.abs(network.predict_many(FieldGrid(LOW, HIGH).points))))


def test_units_beyond_the_cap_keep_the_largest_weights() -> None:
    weights = np.array([0.01, -0.5, 0.2, 0.03])
    network = MRAN.from_units(np.eye(4, 3), np.full((4, 3), 0.1), weights)
    drawn = units_to_draw(network, cap=2)
    assert drawn.total == 4
    np.testing.assert_allclose(sorted(drawn.weights), [-0.5, 0.2])


def test_colour_limit_rounds_up_to_a_one_two_five_step() -> None:
    assert colour_limit(np.array([0.0])) == pytest.approx(0.05)
    assert colour_limit(np.array([0.061])) == pytest.approx(0.1)
    assert colour_limit(np.array([-0.13])) == pytest.approx(0.2)
    assert colour_limit(np.array([0.3])) == pytest.approx(0.5)


def test_colours_run_from_closer_through_neutral_to_farther() -> None:
    colours = diverging_colours(np.array([-0.2, 0.0, 0.1, 0.05]), 0.1)
    assert tuple(colours[0]) == CLOSER_RGB  # clipped at the limit
    assert tuple(colours[1]) == NEUTRAL_RGB
    assert tuple(colours[2]) == FARTHER_RGB
    assert colours.dtype == np.uint8


def test_box_has_twelve_axis_aligned_edges() -> None:
    edges = box_edges(np.array(LOW), np.array(HIGH))
    assert edges.shape == (12, 2, 3)
    assert np.all(np.sum(~np.isclose(edges[:, 0], edges[:, 1]), axis=1) == 1)


def test_vertical_fov_of_a_sixty_degree_four_by_three_camera() -> None:
    fov = vertical_fov()
    assert math.tan(fov / 2) * CAMERA_ASPECT == pytest.approx(math.tan(math.radians(CAMERA_HFOV_DEG / 2)))
    assert math.degrees(fov) == pytest.approx(46.83, abs=0.01)
    # viser draws a cone scale / cbrt(tan²(fov/2)·aspect/3) deep.
    half = math.tan(fov / 2)
    assert frustum_scale(0.25, fov) / (half * half * CAMERA_ASPECT / 3) ** (1 / 3) == pytest.approx(0.25)


@pytest.fixture(scope="module")
def bare_server():
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield server
    server.stop()


def test_trail_keeps_the_last_seconds_and_skips_tiny_steps(bare_server: viser.ViserServer) -> None:
    trail = ToolTrail(bare_server, name="/test_trail", seconds=10.0, min_step=0.002, capacity=50)
    for i in range(30):
        trail.add(float(i), np.array([0.01 * i, 0.0, 1.0]))
    trail.add(29.5, np.array([0.29 + 0.0005, 0.0, 1.0]))  # under min_step: skipped
    assert len(trail) == 10  # t = 20 … 29, the window ends at 29.5
    assert trail.draw()
    assert not trail.draw()  # nothing new
    assert trail.segments().shape == (9, 2, 3)
    trail.add(100.0, np.array([0.0, 0.0, 1.0]))
    assert len(trail) == 1
    assert trail.draw()


# -- where the fields are sampled --------------------------------------------------------------
OUTSIDE = np.array([1.2, -0.95, 0.9])  # [m] where an operator jogged the tool and taught
WIDTH = 0.08  # [m] σ of the taught unit


def test_a_unit_taught_outside_the_work_volume_is_drawn_with_its_peak() -> None:
    network = MRAN.from_units(OUTSIDE[None], np.full((1, 3), WIDTH), np.array([-0.4]))
    picture = FieldPicture.compute(FieldRegion.around(LOW, HIGH), network, ("ada", "gripper"), 7)
    grid, field = picture.grid, picture.field
    assert np.all(grid.low <= OUTSIDE - 2 * WIDTH) and np.all(grid.high >= OUTSIDE + 2 * WIDTH)
    assert np.all(grid.low <= LOW) and np.all(grid.high >= HIGH)  # and the work volume
    assert grid.points.shape == (20 * 20 * 10, 3)  # as many samples as over the work volume
    assert field.peak == pytest.approx(0.4, abs=1e-9)  # the memory's own peak, at the centre
    assert field.peak_offset == pytest.approx(-0.4, abs=1e-9)  # closer
    near = np.linalg.norm(field.points - OUTSIDE, axis=1) < 2 * WIDTH
    assert near.sum() >= 20 and np.all(field.offsets[near] < -0.002)  # a blob around it
    assert np.max(np.abs(field.offsets)) == pytest.approx(field.peak)  # the peak is drawn
    assert "-40.0 cm" in picture.title


def test_a_narrow_unit_between_grid_points_shows_its_full_peak() -> None:
    centre = np.array([1.9, 0.0, 1.025])  # midway between the grid planes along y and z
    network = MRAN.from_units(centre[None], np.full((1, 3), 0.03), np.array([0.12]))
    picture = FieldPicture.compute(FieldRegion.around(LOW, HIGH), network, ("ada", "gripper"), 1)
    assert picture.field.peak == pytest.approx(0.12, abs=1e-9)
    assert "+12.0 cm" in picture.title


@pytest.mark.parametrize("width_m", [0.05, 0.2])  # 0.2 m: the product preset's first width
def test_units_within_the_work_volume_keep_the_grid_on_it(width_m: float) -> None:
    """Also a unit wider than the work volume's depth: the grid keeps its fine spacing."""
    network = MRAN.from_units(np.array([[1.92, 0.0, 1.0]]), np.full((1, 3), width_m), np.array([0.05]))
    grid = FieldPicture.compute(FieldRegion.around(LOW, HIGH), network, ("ada", "gripper"), 1).grid
    np.testing.assert_allclose(grid.low, LOW)
    np.testing.assert_allclose(grid.high, HIGH)


def test_a_far_off_unit_cannot_stretch_the_grid_beyond_the_cell_bound() -> None:
    region = FieldRegion.around(LOW, HIGH, reach_m=1.0)
    np.testing.assert_allclose(region.bound_low, (0.8, -1.55, 0.0))  # not below the floor
    np.testing.assert_allclose(region.bound_high, (3.05, 1.55, 2.45))
    centres = np.array([OUTSIDE, [40.0, 30.0, 25.0], [np.nan, 0.0, 0.0]])
    low, high = region.box(centres, np.full((3, 3), WIDTH))
    np.testing.assert_allclose(low, (1.04, -1.11, 0.6))  # ± 2 widths
    np.testing.assert_allclose(high, region.bound_high)  # clamped, the NaN ignored


def test_the_title_wraps_escapes_names_and_says_when_nothing_is_drawn() -> None:
    region = FieldRegion.around(LOW, HIGH)
    faint = MRAN.from_units(np.array([[1.9, 0.0, 1.0]]), np.full((1, 3), 0.05), np.array([0.001]))
    title = FieldPicture.compute(region, faint, ("<i>eve</i>", "gripper"), 3).title
    assert "overflow-wrap:anywhere" in title
    assert "<i>" not in title and "&lt;i&gt;eve&lt;/i&gt;" in title
    assert "none drawn" in title and "peak" not in title
