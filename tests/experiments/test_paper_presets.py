"""How far "near" may be: Table 1's narrow units against the product preset's wider ones.

The finding behind the ``product`` preset: with Table 1 (κ = 0.1, first width κ·ε =
0.04 m) coming back 2.5 cm off B retrieves only about two thirds of B's offset; with
the product preset's 0.2 m units, 2 cm off retrieves it within 3 %.
"""

from __future__ import annotations

import pytest

from app.experiments.paper_experiment import retrievals, run_paper_experiment

pytestmark = pytest.mark.slow
SHORT = {"segments": 2, "pause": 0.3, "baselines": False}


def test_product_preset_retrieves_b_c_and_a_within_3_percent_from_2_cm_off(cell):
    runs = run_paper_experiment(cell, preset="product", near=0.02, **SHORT)
    for row in retrievals(runs):
        assert row["retrieved_error"] < 0.03, row
        assert row["kept_error"] < 0.03, row


def test_table_1_units_do_not_reach_a_point_2_5_cm_off(cell):
    runs = run_paper_experiment(cell, preset="paper", near=0.025, **SHORT)
    b = retrievals(runs)[0]
    assert b["place"] == "B"
    assert b["retrieved_error"] > 0.2, b  # exp(−(0.025/0.04)²) ≈ 0.68 of the taught offset
