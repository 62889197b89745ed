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
from app.scene.field_layer import box_edges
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
    assert sample.peak == pytest.approx(np.max(np.abs(network.predict_many(
        FieldGrid(LOW, HIGH).points))))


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
