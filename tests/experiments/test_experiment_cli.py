"""``learning-camera experiment paper|operators``: the JSON contract and the files written."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from app.cli import main


@pytest.mark.slow
def test_experiment_paper_json_has_both_tables_and_the_files(tmp_path, capsys):
    argv = ["experiment", "paper", "--json", "--results", str(tmp_path), "--segments", "1", "--pause", "0.2"]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)  # stdout holds the JSON alone
    assert list(out) == ["table2", "table3", "files"]
    for name in ("table2", "table3"):
        assert [row["transition"] for row in out[name]] == [1, 2, 3, 4, 5, 6, 7]
        assert all(list(row) == ["transition", "location", "zoom"] for row in out[name])
    assert [row["zoom"] for row in out["table2"]] == [0.0] * 7
    assert out["table3"][1]["location"] == "A → B"
    assert out["table3"][1]["zoom"] == pytest.approx(-0.5, abs=0.02)
    files = [Path(f) for f in out["files"]]
    assert {f.suffix for f in files} == {".json", ".png"}
    assert all(f.is_file() and f.parent == tmp_path for f in files)
    series = json.loads(next(f for f in files if f.suffix == ".json").read_text())
    assert series["fr_identical_to_plain_control"] is True
    learning = series["runs"]["learning"]
    assert len(learning["time_s"]) == len(learning["zoom_distance_m"]) == len(learning["fr_q_rad"])
    assert set(learning["transition"]) == set(range(1, 8))


def test_experiment_operators_json_prints_the_table(tmp_path, capsys):
    argv = [
        "experiment",
        "operators",
        "--json",
        "--results",
        str(tmp_path),
        "--operators",
        "1",
        "--sessions",
        "2",
        "--visits",
        "3",
        "--points",
        "3",
        "--presets",
        "product",
    ]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert list(out) == ["table", "files"]
    learners = [row["learner"] for row in out["table"]]
    assert learners == [
        "M-RAN local [product]",
        "M-RAN global [product]",
        "shared M-RAN [product]",
        "k-NN table (river)",
        "no learning",
    ]
    assert all(Path(f).is_file() for f in out["files"])


def test_experiment_operators_refuses_an_unknown_preset(tmp_path):
    with pytest.raises(SystemExit, match="unknown preset"):
        main(["experiment", "operators", "--results", str(tmp_path), "--presets", "nope"])
