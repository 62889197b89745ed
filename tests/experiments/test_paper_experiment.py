"""The paper's experiments on the simulated cell: Table 2 (0-state) and Table 3 (learning).

One run of the course (shortened: two GR moves per transition, short pauses) is shared by
the tests of this module. Offsets in metres from the 1.0 m nominal zoom.
"""

from __future__ import annotations

import numpy as np
import pytest

from app.experiments.course import paper_course
from app.experiments.emulated_operator import PAPER_PREFERENCES, EmulatedOperator
from app.experiments.paper_experiment import (
    end_offset,
    fr_identical,
    retrievals,
    run_paper_experiment,
    table,
)
from app.experiments.paper_runs import OPERATOR, TOOL
from app.experiments.steppers import LearningStepper
from app.learning import PreferenceMemory
from app.loop.learning_camera import LearningCamera

pytestmark = pytest.mark.slow
SHORT = {"segments": 2, "pause": 0.3}


@pytest.fixture(scope="module")
def runs(cell):
    """0-state, plain controller and learning runs with Table 1 and B̃ 5 mm off B."""
    return run_paper_experiment(cell, preset="paper", near=0.005, **SHORT)


def test_zero_state_offset_is_exactly_zero_at_every_tick(runs):
    series = runs.zero_state
    assert len(series) > 1000
    assert all(offset == 0.0 for offset in series.learned_offset)
    assert all(zoom == 1.0 for zoom in series.commanded)
    assert not any(series.trained)
    assert [row["zoom"] for row in table(series, runs.legs)] == [0.0] * 7


def test_zero_state_fr_trajectory_is_bit_identical_to_the_plain_camera_control(runs):
    assert len(runs.zero_state) == len(runs.plain)
    for ours, plain in zip(runs.zero_state.fr_q, runs.plain.fr_q, strict=True):
        assert np.array_equal(ours, plain)
    assert fr_identical(runs.zero_state, runs.plain)


def test_zero_state_fr_trajectory_is_bit_identical_with_learning_switched_off(cell, runs):
    from app.control import CellController
    from app.drivers.simulated_servo import simulated_drivers

    cell.select_tool(TOOL)
    fr, gr = simulated_drivers(cell, 0.01)
    camera = LearningCamera(CellController(cell, fr, gr, 0.01), PreferenceMemory(3))
    locations = {name: np.array(loc.position) for name, loc in cell.description.locations.items()}
    operator = EmulatedOperator(corrects=False, **SHORT)
    off = operator.run(LearningStepper(camera, OPERATOR, TOOL, learn=False), paper_course(locations, 0.005))
    assert fr_identical(runs.zero_state, off)


def test_the_fr_moves_during_the_zero_state_run(runs):
    """Bit-identity is not the trivial kind: the camera follows the GR along the course."""
    q = np.array(runs.zero_state.fr_q)
    assert np.ptp(q, axis=0).max() > 0.1  # [rad]


def test_learning_run_teaches_what_the_operator_prefers(runs):
    for place, taught_in, _ in (("B", 2, 4), ("C", 3, 6), ("A", 5, 7)):
        taught = end_offset(runs.learning, taught_in)
        assert taught == pytest.approx(PAPER_PREFERENCES[place], abs=0.02), place
    assert any(runs.learning.trained)


def test_offsets_retrieved_near_b_c_and_a_are_within_3_percent_of_those_taught(runs):
    for row in retrievals(runs):
        assert row["retrieved_error"] < 0.03, row


def test_teaching_a_leaves_b_and_c_within_3_percent(runs):
    rows = {row["place"]: row for row in retrievals(runs)}
    for place in "BC":
        assert rows[place]["kept_error"] < 0.03, rows[place]


def test_memory_grows_one_unit_per_taught_place(runs):
    assert runs.memory.network(OPERATOR, TOOL).n_units == 3
