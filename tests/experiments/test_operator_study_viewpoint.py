"""The operator study with viewpoint preferences: zoom and viewpoint corrections together."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from app.experiments.learners import NoLearning, TableMemory
from app.experiments.operator_study import StudyConfig, make_world
from app.experiments.study import run_visits, session_figures
from app.learning.presets import preset_parameters

CONFIG = StudyConfig(
    operators=3, sessions=5, visits=8, points=9, seed=3, presets=("product",), viewpoint=True
)


def test_the_viewpoint_leaves_the_zoom_world_as_it_was():
    (ops_v, visits_v), (ops, visits) = make_world(CONFIG), make_world(replace(CONFIG, viewpoint=False))
    assert [v.position.tolist() for v in visits_v] == [v.position.tolist() for v in visits]
    p = visits[0].position
    for a, b in zip(ops_v, ops, strict=True):
        assert a.tolerance == b.tolerance and b.view_preferences is None
        assert a.preferred_offset(visits[0].tool, p) == b.preferred_offset(visits[0].tool, p)
        azimuth, elevation = a.preferred_viewpoint(visits[0].tool, p)
        assert abs(azimuth) <= np.radians(60) and abs(elevation) <= np.radians(30)


@pytest.mark.slow
def test_the_memory_learns_the_viewpoint_and_the_baseline_does_not():
    operators, visits = make_world(CONFIG)
    params = {**preset_parameters("product"), "ekf": "local"}
    learned = session_figures(
        run_visits(TableMemory(3, params), operators, visits, seed=CONFIG.seed), CONFIG.operators
    )
    baseline = session_figures(
        run_visits(NoLearning(), operators, visits, seed=CONFIG.seed), CONFIG.operators
    )
    assert learned[0].view_interventions > 2.0, "the operators do want another viewpoint"
    assert learned[0].interventions >= learned[0].view_interventions
    assert learned[-1].interventions < 0.5 * learned[0].interventions
    assert learned[-1].view_interventions < 0.5 * learned[0].view_interventions
    assert learned[-1].view_arrival_error_deg < 0.5 * learned[0].view_arrival_error_deg
    assert baseline[-1].view_interventions >= 0.7 * baseline[0].view_interventions
    assert sum(f.gave_up for f in learned) == 0
