"""``learning-camera experiment visibility``: the JSON contract, the targets with avoidance,
and a time series from which visibility can be recomputed.

The crossing course is the one run here (about 8000 ticks for both runs): the GR's arm is
turned toward the camera's side and jogged across the line of sight.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from app.cli import main
from app.control.cell_controller import SIGHT_REPORT_DISTANCE
from app.kinematics import CellConfiguration
from app.kinematics.line_of_sight import LineOfSightQuery

pytestmark = pytest.mark.slow
KEYS = [
    "course",
    "avoidance",
    "ticks",
    "visible_ratio",
    "min_los_clearance_m",
    "occluded_ticks",
    "pointing_error_p99_deg",
    "min_clearance_m",
    "stalled_moves",
]


@pytest.fixture(scope="module")
def output(tmp_path_factory):
    """The command's JSON and its files for the crossing course."""
    folder = tmp_path_factory.mktemp("visibility")
    import contextlib
    import io

    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        assert (
            main(["experiment", "visibility", "--json", "--results", str(folder), "--courses", "crossing"])
            == 0
        )
    return json.loads(buffer.getvalue())


def test_json_has_one_row_per_course_and_setting(output):
    assert list(output) == ["courses", "files"]
    rows = output["courses"]
    assert [(r["course"], r["avoidance"]) for r in rows] == [("crossing", False), ("crossing", True)]
    assert all(list(row) == KEYS for row in rows)


def test_avoidance_keeps_the_tool_in_sight_where_it_was_hidden(output):
    off, on = output["courses"]
    assert off["occluded_ticks"] > 100, "the course must hide the tool without the level"
    assert on["visible_ratio"] >= 0.999
    assert on["min_los_clearance_m"] > 0.0
    assert on["pointing_error_p99_deg"] <= 2.0
    assert on["min_clearance_m"] >= 0.06 - 1e-4  # level (c)'s stop distance, never breached


def test_the_files_are_a_figure_per_course_and_a_recomputable_time_series(cell, output):
    files = [Path(f) for f in output["files"]]
    assert sorted(f.name for f in files) == ["visibility_crossing.png", "visibility_time_series.json"]
    assert all(f.is_file() and f.stat().st_size > 0 for f in files)
    series = json.loads(next(f for f in files if f.suffix == ".json").read_text())
    assert series["fr_joints"] == list(cell.fr.joint_names)
    assert series["gr_joints"] == list(cell.gr.joint_names)
    query = LineOfSightQuery(cell)
    cell.select_tool(series["tool"])
    for run, row in zip(series["runs"], output["courses"], strict=True):
        assert len(run["fr_q_rad"]) == len(run["gr_q"]) == len(run["visible"]) == row["ticks"]
        assert sum(not v for v in run["visible"]) == row["occluded_ticks"]
        # Any tick recomputed from the joints stored (rounded to 1 µrad) agrees.
        for tick in np.linspace(0, row["ticks"] - 1, 40).astype(int):
            q = np.concatenate([run["fr_q_rad"][tick], run["gr_q"][tick]])
            sight = query.measure(CellConfiguration(cell, q), SIGHT_REPORT_DISTANCE)
            if abs(sight.clearance) > 1e-4:  # not on the edge, where rounding may flip it
                assert sight.visible == run["visible"][tick]
            assert sight.clearance == pytest.approx(run["los_clearance_m"][tick], abs=1e-4)
