"""The REST routes with the app's test client (lifespan included)."""

from __future__ import annotations

import subprocess
import sys

import pytest
from support.app_client import app_client

from app.settings import Settings


@pytest.fixture
def client(tmp_path):
    """A test client logged in as the first admin (session cookie set)."""
    with app_client(tmp_path, logged_in="cookie") as test_client:
        yield test_client


def test_health_says_the_loop_runs(client):
    assert client.get("/api/health").json() == {"status": "ok", "loop_running": True}


def test_tools_are_those_of_the_cell_file(client):
    names = [t["name"] for t in client.get("/api/tools").json()]
    assert names == ["laser_vibrometer", "gripper", "inspection_probe"]


def test_state_without_a_controller_is_halted(client):
    state = client.get("/api/state").json()
    assert state["mode"] == "halted"
    assert state["halt_reason"] == "no controlling connection"
    assert state["zoom"]["nominal"] == 1.0 and state["zoom"]["learned_offset"] == 0.0
    assert len(state["gr"]["q"]) == 9 and len(state["fr"]["q"]) == 6


def test_session_mounts_another_tool_while_halted(client):
    before = client.get("/api/state").json()["gr"]["tool_position"]
    answer = client.put("/api/session", json={"tool": "inspection_probe"})
    assert answer.status_code == 200 and answer.json()["tool"] == "inspection_probe"
    state = client.get("/api/state").json()
    assert state["tool"] == "inspection_probe"
    after = state["gr"]["tool_position"]
    assert after[0] - before[0] == pytest.approx(0.30 - 0.22, abs=1e-6)  # longer TCP along x


@pytest.mark.parametrize(
    ("body", "status"),
    [
        ({"tool": "welding_torch"}, 404),
        ({"tool": ""}, 422),
        ({"tool": 3}, 422),
        ({"tool": "gripper", "extra": 1}, 422),
        ([], 422),
    ],
)
def test_bad_session_updates_are_refused_and_change_nothing(client, body, status):
    answer = client.put("/api/session", json=body)
    assert answer.status_code == status
    assert answer.json()["detail"]
    assert client.get("/api/session").json()["tool"] == "laser_vibrometer"


def test_estop_latches_and_reset_releases(client):
    assert client.post("/api/estop").json()["mode"] == "estop"
    import time

    time.sleep(0.05)
    assert client.get("/api/state").json()["mode"] == "estop"
    assert client.post("/api/estop/reset").json()["mode"] == "halted"
    time.sleep(0.05)
    assert client.get("/api/state").json()["mode"] == "halted"


def test_oversize_body_is_refused_with_413(client):
    answer = client.put(
        "/api/session",
        content=b"{" + b" " * (3 * 1024 * 1024) + b"}",
        headers={"content-type": "application/json"},
    )
    assert answer.status_code == 413


def test_loop_timing_reports_wall_and_on_cpu_time_per_tick(client):
    timing = client.get("/api/diagnostics/loop").json()
    assert timing["ticks"] > 0 and timing["rate_hz"] == 100.0
    assert 0 < timing["compute_p50_ms"] <= timing["compute_p99_ms"] <= timing["compute_max_ms"]
    # The thread's CPU time is taken within each tick's wall interval, so never above it.
    assert 0 < timing["compute_cpu_p50_ms"] <= timing["compute_p50_ms"]
    assert timing["compute_cpu_p50_ms"] <= timing["compute_cpu_p99_ms"] <= timing["compute_p99_ms"]


def test_openapi_schema_is_served(client):
    schema = client.get("/openapi.json").json()
    assert "/api/state" in schema["paths"] and "/api/estop/reset" in schema["paths"]


def test_settings_come_from_lcp_environment(monkeypatch):
    monkeypatch.setenv("LCP_CONTROL_RATE_HZ", "250")
    monkeypatch.setenv("LCP_MRAN_PARAMS", '{"kappa": 0.5}')
    settings = Settings()
    assert settings.control_rate_hz == 250.0 and settings.mran_params == {"kappa": 0.5}
    assert settings.train_every == 25


def test_settings_refuse_nonsense(monkeypatch):
    monkeypatch.setenv("LCP_CONTROL_RATE_HZ", "1000")
    with pytest.raises(ValueError):
        Settings()


@pytest.mark.parametrize(
    ("environment", "complaint"),
    [
        (
            {"LCP_CONTROL_WAIT": "spin", "LCP_CONTROL_CPU": "1", "LCP_CONTROL_REALTIME_PRIORITY": "10"},
            "starve",
        ),
        ({"LCP_CONTROL_WAIT": "spin"}, "needs control_cpu"),
        ({"LCP_CONTROL_CPU": "1", "LCP_CONTROL_PROCESS": "false"}, "needs control_process=true"),
        ({"LCP_CONTROL_CPU": "-1"}, "greater than or equal to 0"),
        ({"LCP_CONTROL_WAIT": "poll"}, "'sleep' or 'spin'"),
    ],
)
def test_settings_refuse_control_scheduling_that_cannot_work(monkeypatch, environment, complaint):
    for name, value in environment.items():
        monkeypatch.setenv(name, value)
    with pytest.raises(ValueError, match=complaint):
        Settings()


def test_serve_help_lists_the_settings():
    out = subprocess.run(
        [sys.executable, "-m", "app", "serve", "--help"], capture_output=True, text=True, check=True
    ).stdout
    for name in (
        "--host",
        "--port",
        "LCP_HOST",
        "LCP_PORT",
        "LCP_DATA_DIR",
        "LCP_CONTROL_RATE_HZ",
        "LCP_NOMINAL_ZOOM_M",
        "LCP_MAX_CHANGE_M",
        "LCP_ERR_THRESHOLD_M",
        "LCP_INPUT_TIMEOUT_MS",
        "LCP_MRAN_PRESET",
        "LCP_CONTROL_WAIT",
        "LCP_CONTROL_CPU",
    ):
        assert name in out
