"""The camera finds the GR tool and the commanded zoom distance from random start poses."""

from __future__ import annotations

import numpy as np
import pytest

from app.control import CellController
from app.control.tool_course import drive_tool_to

ZOOM = 1.0  # [m] the nominal zoom distance
SETTLE_STEPS = 300  # 3 s at 100 Hz


def _random_start(controller: CellController, rng: np.random.Generator) -> np.ndarray:
    """A start pose of the FR within ±0.15 rad of its ready pose, clear of everything.

    The spread is bounded by what 3 s can undo: the camera moves at most 250 mm/s, so a
    start pose far from any view of the target cannot converge in 3 s by design.
    """
    cell = controller.cell
    ready = np.asarray(cell.description.fr_ready)
    while True:
        q = np.clip(ready + rng.uniform(-0.15, 0.15, 6), cell.fr.lower, cell.fr.upper)
        controller.fr_driver.set_positions(q)
        configuration = controller.read_state()
        clearance = controller.distances.min_distance(
            configuration, ("fr-gr", "fr-structure"), controller._excluded
        )
        if clearance > controller.camera.parameters.constraint_distance:
            return q


@pytest.mark.slow
def test_camera_converges_from_random_starts_on_200_tool_positions(controller):
    cell = controller.cell
    rng = np.random.default_rng(2011)
    goals = cell.description.sample_work_points(200, rng)
    stop = controller.camera.parameters.stop_distance
    margin_low, margin_high = cell.fr.lower, cell.fr.upper
    failures = []
    for index, goal in enumerate(goals):
        remaining = drive_tool_to(controller, goal, move_fr=True)  # the camera follows
        assert remaining < 2e-3, f"GR did not reach {goal} ({remaining:.4f} m left)"
        _random_start(controller, rng)
        controller.camera.reset()
        least_clearance = np.inf
        for _ in range(SETTLE_STEPS):
            step = controller.step(np.zeros(4), ZOOM, move_gr=False)
            least_clearance = min(least_clearance, step.fr_clearance)
            assert np.all(step.fr_q >= margin_low) and np.all(step.fr_q <= margin_high)
        final = controller.step(np.zeros(4), ZOOM, move_gr=False, move_fr=False)
        if final.pointing_error_deg >= 0.5 or abs(final.zoom_distance - ZOOM) > 0.005:
            failures.append(
                (
                    index,
                    goal.round(3).tolist(),
                    round(final.pointing_error_deg, 3),
                    round(final.zoom_distance, 4),
                )
            )
        assert least_clearance >= stop, f"clearance {least_clearance:.3f} m under level (c)"
    assert controller.fr_driver.limited_steps == 0, "the servo had to cut a command"
    assert not failures, f"{len(failures)} of 200 did not converge in 3 s: {failures}"
