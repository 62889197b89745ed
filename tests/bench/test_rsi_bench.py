"""``bench rsi`` runs the drivers against simulated controllers and prints the promised figures
(no speed is asserted: the figures are for docs/performance.md)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

LINK_FIGURES = {"robot", "packets", "answer_p50_ms", "answer_p99_ms", "late_answers",
                "max_consecutive_late"}  # the issue's --json contract


@pytest.mark.slow
def test_bench_rsi_measures_both_links() -> None:
    done = subprocess.run(
        [sys.executable, "-m", "app", "bench", "rsi", "--seconds", "1", "--cycle-ms", "12", "--json"],
        capture_output=True, text=True, timeout=300,
    )
    assert done.returncode == 0, done.stderr
    figures = json.loads(done.stdout)
    assert figures["cycle_ms"] == 12 and figures["seconds"] == 1.0
    assert [link["robot"] for link in figures["links"]] == ["fr", "gr"]
    for link in figures["links"]:
        assert link.keys() >= LINK_FIGURES
        assert link["packets"] >= 40  # 1 s at 12 ms, after the connection
        assert 0 < link["answer_p50_ms"] <= link["answer_p99_ms"]
        assert 0 <= link["late_answers"] <= link["packets"]
        assert link["robot_cycles"] >= link["packets"] and link["faults"] is None
