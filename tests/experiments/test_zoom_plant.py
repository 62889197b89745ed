"""The study's lag model of the camera distance against the full two-robot controller."""

from __future__ import annotations

import numpy as np
import pytest

from app.control.tool_course import drive_tool_to
from app.experiments.zoom_plant import CAMERA_SPEED_CAP, ZoomPlant


@pytest.mark.slow
@pytest.mark.parametrize("place", ["B", "C"])
def test_lag_model_follows_a_zoom_ramp_within_1_cm_of_the_full_controller(controller, place):
    goal = np.array(controller.cell.description.locations[place].position)
    drive_tool_to(controller, goal, move_fr=True)
    for _ in range(200):
        step = controller.step(np.zeros(4), 1.0, move_gr=False)
    plant = ZoomPlant(controller.dt, distance=step.zoom_distance, position_noise=0.0)
    plant.place_tool(goal)
    command, worst = 1.0, 0.0
    for target in (0.5, 1.6, 1.0):  # [m] ramps at 0.2 m/s, the full-deflection correction
        for _ in range(800):
            command += float(np.clip(target - command, -0.002, 0.002))
            real = controller.step(np.zeros(4), command, move_gr=False).zoom_distance
            model = plant.step(np.zeros(4), command).zoom_distance
            worst = max(worst, abs(real - model))
    assert worst < 0.01


def test_plant_converges_to_the_command_without_exceeding_the_speed_cap():
    plant = ZoomPlant(0.01, distance=1.0, position_noise=0.0)
    distances = [plant.step(np.zeros(4), 0.5).zoom_distance for _ in range(400)]
    assert distances[-1] == pytest.approx(0.5, abs=1e-4)
    assert np.max(np.abs(np.diff(distances))) <= CAMERA_SPEED_CAP * 0.01 + 1e-12


def test_plant_measures_a_still_tool_with_small_noise_held_for_a_policy_tick():
    plant = ZoomPlant(0.01, position_noise=5e-5, rng=np.random.default_rng(1))
    plant.place_tool(np.array([2.0, 0.0, 1.0]))
    seen = []
    for _ in range(100):
        seen.append(plant.read_state().frame_position("tool"))
        plant.step(np.zeros(4), 1.0)
    seen = np.array(seen)
    assert np.abs(seen - [2.0, 0.0, 1.0]).max() < 5e-4
    assert len({tuple(row) for row in seen}) == 10  # a new reading every 10 ticks
