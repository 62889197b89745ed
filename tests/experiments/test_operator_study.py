"""The operator study: the M-RAN memory needs fewer and fewer corrections, the baselines not."""

from __future__ import annotations

import pytest

from app.experiments.learners import learner_factories
from app.experiments.operator_study import StudyConfig, make_world, summary
from app.experiments.study import run_visits, session_figures

CONFIG = StudyConfig(operators=3, sessions=5, visits=8, points=9, seed=3, presets=("paper", "product"))
MRAN = [f"M-RAN {mode} [{preset}]" for preset in CONFIG.presets for mode in ("local", "global")]


pytestmark = pytest.mark.slow  # the simulated operator study, tens of seconds


@pytest.fixture(scope="module")
def curves():
    """Learning curves of every learner but the (slow) k-NN on a small seeded study."""
    operators, visits = make_world(CONFIG)
    return {
        name: session_figures(run_visits(make(), operators, visits, seed=CONFIG.seed), CONFIG.operators)
        for name, make in learner_factories(CONFIG.presets).items()
        if not name.startswith("k-NN")
    }


@pytest.mark.slow
@pytest.mark.parametrize("learner", MRAN)
def test_mran_interventions_fall_and_end_below_no_learning_and_shared_memory(curves, learner):
    counts = [f.interventions for f in curves[learner]]
    assert counts[-1] < counts[0]
    assert sum(counts[-2:]) < sum(counts[:2])
    preset = learner[learner.index("[") :]
    for baseline in ("no learning", f"shared M-RAN {preset}"):
        assert counts[-1] < curves[baseline][-1].interventions, baseline
    errors = [f.arrival_error for f in curves[learner]]
    assert errors[-1] < errors[0] / 2


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["local", "global"])
def test_the_product_preset_needs_fewer_corrections_than_table_1(curves, mode):
    def total(name: str) -> float:
        return sum(f.interventions for f in curves[name])

    assert total(f"M-RAN {mode} [product]") < 0.6 * total(f"M-RAN {mode} [paper]")
    assert sum(f.gave_up for f in curves[f"M-RAN {mode} [product]"]) == 0


@pytest.mark.slow
def test_without_learning_the_operator_corrects_as_much_in_the_last_session_as_in_the_first(curves):
    counts = [f.interventions for f in curves["no learning"]]
    assert counts[-1] >= 0.7 * counts[0]


def test_the_world_is_the_same_for_the_same_seed():
    (ops_a, visits_a), (ops_b, visits_b) = make_world(CONFIG), make_world(CONFIG)
    assert [v.position.tolist() for v in visits_a] == [v.position.tolist() for v in visits_b]
    assert [o.tolerance for o in ops_a] == [o.tolerance for o in ops_b]
    assert len(visits_a) == CONFIG.operators * CONFIG.sessions * CONFIG.visits


def test_summary_reports_first_and_last_session(curves):
    rows = {row["learner"]: row for row in summary(curves)}
    local = curves["M-RAN local [product]"]
    row = rows["M-RAN local [product]"]
    assert row["interventions_first"] == pytest.approx(local[0].interventions, abs=0.005)
    assert row["interventions_last"] == pytest.approx(local[-1].interventions, abs=0.005)
