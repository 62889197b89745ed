"""``bench rsi`` runs the served cell (or the drivers alone) against simulated controllers and
prints the promised figures (no speed is asserted: the figures are for docs/performance.md)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

LINK_FIGURES = {
    "robot",
    "packets",
    "answer_p50_ms",
    "answer_p99_ms",
    "late_answers",
    "max_consecutive_late",
    "setpoint_accel_max_deg_s2",
    "setpoint_jerk_p99_deg_s3",
    "stalled_cycles",
}  # the issues' --json contract


@pytest.mark.slow
def test_bench_rsi_serves_the_cell_and_measures_both_links_at_the_robot() -> None:
    done = subprocess.run(
        [sys.executable, "-m", "app", "bench", "rsi", "--seconds", "2", "--cycle-ms", "12", "--json"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    figures = json.loads(done.stdout)
    assert figures["level"] == "service"  # the default
    assert figures["cycle_ms"] == 12 and figures["seconds"] == 2.0
    assert len(figures["load"]) == 2 and all(load >= 0 for load in figures["load"])
    assert [link["robot"] for link in figures["links"]] == ["fr", "gr"]
    for link in figures["links"]:
        assert link.keys() >= LINK_FIGURES
        assert link["packets"] > 0 and link["answers"] > 0
        assert 0 < link["answer_p50_ms"] <= link["answer_p99_ms"] <= link["answer_max_ms"]
        assert 0 <= link["max_consecutive_late"] <= link["late_answers"]
        assert link["driver_sessions"] == 1 and link["refused_answers"] == 0
        assert link["robot_stop_reason"] is None  # the controllers' monitoring saw no step


@pytest.mark.slow
def test_bench_rsi_driver_level_measures_both_links() -> None:
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "app",
            "bench",
            "rsi",
            "--level",
            "driver",
            "--seconds",
            "1",
            "--cycle-ms",
            "12",
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    figures = json.loads(done.stdout)
    assert figures["level"] == "driver"
    assert figures["cycle_ms"] == 12 and figures["seconds"] == 1.0
    assert [link["robot"] for link in figures["links"]] == ["fr", "gr"]
    for link in figures["links"]:
        assert link.keys() >= LINK_FIGURES
        assert link["packets"] >= 40  # 1 s at 12 ms, after the connection
        assert 0 < link["answer_p50_ms"] <= link["answer_p99_ms"]
        assert 0 <= link["late_answers"] <= link["packets"]
        assert link["robot_cycles"] >= link["packets"] and link["faults"] is None
        # The controllers' monitoring saw no step (the smoothness figures are reported, not
        # asserted: a sine at a 12 ms cycle may dip within the acceleration limit under load).
        assert link["robot_stop_reason"] is None
    gantry = figures["links"][1]
    assert gantry["setpoint_accel_max_mm_s2"] is not None and gantry["gantry_speed_ratio"] > 0
