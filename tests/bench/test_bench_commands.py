"""The ``bench`` commands run and print the figures they promise (not timed tests:
nothing here asserts a speed)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

pytestmark = pytest.mark.slow  # the benches themselves, for seconds

SERVICE_FIGURES = {
    "rate_hz",
    "tick_p50_ms",
    "tick_p99_ms",
    "late_ratio",
    "rtt_p50_ms",
    "rtt_p99_ms",
}  # the issue's --json contract
VIDEO_FIGURES = {
    "width",
    "height",
    "fps_source",
    "fps_displayed",
    "latency_p50_ms",
    "latency_p99_ms",
    "frames",
}


def _bench(*args: str) -> dict:
    done = subprocess.run(
        [sys.executable, "-m", "app", "bench", *args, "--json"], capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def test_bench_control_times_the_step_and_its_kinematics_baseline() -> None:
    figures = _bench("control", "--steps", "50", "--gap-ms", "1", "--wait", "sleep")
    assert figures["steps"] == 50 and figures["gap_ms"] == 1.0 and figures["wait"] == "sleep"
    assert 0 < figures["kinematics_p50_ms"] <= figures["kinematics_p99_ms"]
    assert 0 < figures["step_p50_ms"] <= figures["step_p99_ms"]
    # A control step runs the kinematics and much more (distances, two solves, limits).
    assert figures["step_p50_ms"] > figures["kinematics_p50_ms"]
    # The same step without the line of sight, timed alternately with it on the same course.
    assert 0 < figures["without_sight_p50_ms"] <= figures["without_sight_p99_ms"]
    assert figures["sight_p50_ratio"] == pytest.approx(
        figures["step_p50_ms"] / figures["without_sight_p50_ms"]
    )
    assert figures["sight_p99_ratio"] == pytest.approx(
        figures["step_p99_ms"] / figures["without_sight_p99_ms"]
    )


def test_bench_control_times_algorithm_1_with_a_small_and_the_largest_memory() -> None:
    figures = _bench("control", "--steps", "40", "--memory-units", "2000")
    rows = figures["algorithm_1_ticks"]
    assert [row["memory_units"] for row in rows] == [10, 2000]
    for row in rows:
        assert 0 < row["tick_p50_ms"] <= row["tick_p99_ms"] <= row["tick_max_ms"]
        assert 0 < row["policy_tick_p50_ms"] <= row["policy_tick_p99_ms"]
        assert row["budget_ms"] == 10.0


@pytest.mark.slow
@pytest.mark.parametrize("source", ["lavfi", "mjpeg"])
def test_bench_video_reads_the_displayed_frames_and_reports_the_figures(source) -> None:
    figures = _bench("video", "--seconds", "3", "--source", source)
    assert figures["source"] == source
    assert figures.keys() >= VIDEO_FIGURES
    assert (figures["width"], figures["height"], figures["fps_source"]) == (640, 480, 30.0)
    assert figures["frames"] > 10 and figures["views"] is True and figures["console_errors"] == []
    assert 0 < figures["latency_p50_ms"] <= figures["latency_p99_ms"]
    assert 0 < figures["fps_displayed"] <= 31.0  # never more frames than the source made


@pytest.mark.slow
def test_bench_service_measures_a_real_server_under_an_operator() -> None:
    figures = _bench("service", "--seconds", "2", "--rates", "100", "--control", "process")
    (run,) = figures["runs"]
    assert run.keys() >= SERVICE_FIGURES
    assert run["rate_hz"] == 100.0 and run["control"] == "process" and run["wait"] == "sleep"
    assert run["mode_at_end"] == "running"  # the operator drove all along
    assert run["ticks"] >= 150 and run["acks"] >= 50  # 2 s at 100 Hz, input at 50 Hz
    assert 0 < run["tick_p50_ms"] <= run["tick_p99_ms"] and 0 <= run["late_ratio"] <= 1
    assert 0 < run["rtt_p50_ms"] <= run["rtt_p99_ms"]
    assert 0 < figures["floor_step_p50_ms"] <= figures["floor_step_p99_ms"]


@pytest.mark.slow
def test_bench_service_record_pairs_runs_off_and_on_and_reports_the_recording() -> None:
    figures = _bench("service", "--record", "--seconds", "2", "--rates", "100", "--rounds", "1")
    off, on = figures["record_runs"]
    assert (off["recording"], on["recording"]) == (False, True) and off["round"] == on["round"] == 1
    assert off["recording_bytes"] is None  # nothing recorded with LCP_RECORDING off
    assert on["recording_bytes"] > 0 and on["recording_dropped"] == 0
    (row,) = figures["record_summary"]
    assert row["tick_p99_pair_ratios"] == [pytest.approx(on["tick_p99_ms"] / off["tick_p99_ms"])]
    assert row["tick_p99_ratio"] == pytest.approx(row["tick_p99_on_ms"] / row["tick_p99_off_ms"])
    assert row["dropped"] == 0 and row["recording_mb_per_hour"] > 0


@pytest.mark.slow
def test_bench_service_video_pairs_runs_without_and_with_a_watched_camera() -> None:
    cpu = max(os.sched_getaffinity(0))  # the cell PC's arrangement: the control process pinned
    figures = _bench(
        "service", "--video", "--seconds", "2", "--rates", "100", "--rounds", "1", "--control-cpu", str(cpu)
    )
    off, on = figures["video_runs"]
    assert (off["video"], on["video"]) == (False, True)
    assert off["control_cpu"] == on["control_cpu"] == cpu
    assert off["video_frames_received"] is None and on["video_frames_received"] > 30  # a viewer decoded
    assert on["mode_at_end"] == "running"
    (row,) = figures["video_summary"]
    assert row["tick_p99_ratio"] == pytest.approx(on["tick_p99_ms"] / off["tick_p99_ms"])


@pytest.mark.slow
def test_bench_service_times_the_estop_against_observers() -> None:
    figures = _bench("service", "--observers", "0", "12", "--presses", "3")
    baseline, loaded = figures["observer_runs"]
    assert baseline["observers"] == 0 and loaded["observers"] == 12
    # 12 sockets over the accounts the default cap of 5 per account needs, none refused.
    assert loaded["accounts"] == 3 and loaded["opened"] == 12 and loaded["refused"] == 0
    assert loaded["observer_closes"] == {}  # nobody was dropped
    for run in (baseline, loaded):
        for figure in ("estop_ms", "estop_shown_ms", "health_ms"):
            assert 0 < run[figure]["p50"] <= run[figure]["p99"] <= run[figure]["max"]
    # Observers watch at the lower observer rate; the operator gets the full stream.
    assert 0 < loaded["observer_states_per_s_mean"] < loaded["operator_states_per_s"]


def test_bench_service_pairs_runs_in_one_arrangement_only() -> None:
    done = subprocess.run(
        [sys.executable, "-m", "app", "bench", "service", "--video", "--control-cpu", "0", "any"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode != 0 and "--video takes one --control-cpu" in done.stderr


def test_bench_service_refuses_a_cpu_that_is_not_a_number() -> None:
    done = subprocess.run(
        [sys.executable, "-m", "app", "bench", "service", "--control-cpu", "x"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2 and "a CPU number or 'any'" in done.stderr


@pytest.mark.slow
@pytest.mark.browser
def test_bench_console_drives_the_console_and_reports_the_targets() -> None:
    from support.browser_setup import chromium_or_skip

    chromium_or_skip()
    figures = _bench("console", "--seconds", "4")
    from app.settings import Settings

    assert figures["states"] >= 0.5 * Settings().observer_state_rate_hz * 4  # the observer saw the drive
    assert figures["gr_travelled_m"] > 0.05 and figures["cell_view_fps"] > 0
    assert 0 <= figures["input_age_p50_ms"] <= figures["input_age_p99_ms"] <= figures["input_age_max_ms"]
    assert figures["targets"] == {"input_age_p99_ms": 50.0, "view_fps": 10.0}
    assert isinstance(figures["missed_targets"], list) and "cpu_share" in figures


LINK_FIGURES = {"delay_ms", "jitter_ms", "loss", "holds", "rearms", "input_age_p99_ms", "travelled_ratio"}


@pytest.mark.slow
def test_bench_link_drives_each_line_and_reports_the_figures() -> None:
    figures = _bench("link", "--seconds", "3")
    lines = figures["lines"]
    assert lines[0]["link"] == "direct" and len(lines) == 5
    for line in lines:
        assert line.keys() >= LINK_FIGURES  # the issue's --json contract
        assert line["seconds"] >= 3.0 and line["travelled_m"] > 0.1
        assert 0 < line["input_age_p50_ms"] <= line["input_age_p99_ms"]
    assert lines[0]["travelled_ratio"] == 1.0
    # The last is the baseline: the held websocket with every late input a halt.
    assert (lines[-1]["hold_ms"], lines[-1]["channel"], lines[-1]["holds"]) == (250.0, False, 0)
