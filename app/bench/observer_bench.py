"""``learning-camera bench service --observers N …``: the e-stop and health against N observers.

For each N the service runs as its own process (as ``learning-camera serve``, default
settings); an operator drives at 50 Hz with the deadman held, and N observing websockets
are opened by a load generator in a process of its own (:mod:`app.bench.observer_load`),
spread over as many accounts as the per-account socket cap needs
(``LCP_MAX_SOCKETS_PER_OPERATOR``; the issue's 20 accounts × 10 where the cap allows it).
Then, spaced by 100 ms: ``POST /api/estop`` (latency to its answer, and to the operator's
websocket showing ``estop``), ``GET /api/health``, and ``POST /api/estop/reset``; the
operator re-presses the deadman between two e-stops. Also measured: the observers' state
rate, the operator's, and the loop's tick p99 and late share. N = 0 is the baseline of the
same run.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import httpx
import numpy as np

from app.bench.console_client import ConsoleClient
from app.bench.server_process import ServerProcess, start_server

OBSERVER_PASSWORD = "observer-password-1"  # the bench's own throwaway accounts
SOCKETS_PER_ACCOUNT = 10  # as many as the cap allows, up to this


def _accounts(server: ServerProcess, admin: str, count: int) -> list[str]:
    """Session tokens of ``count`` observer accounts, created for the run."""
    auth = {"Authorization": f"Bearer {admin}"}
    tokens = []
    for index in range(count):
        name = f"observer{index:03d}"
        httpx.post(
            f"{server.http}/api/operators",
            json={"name": name, "password": OBSERVER_PASSWORD, "role": "operator"},
            headers=auth,
        ).raise_for_status()
        tokens.append(server.login(name, OBSERVER_PASSWORD))
    return tokens


def _open_observers(
    server: ServerProcess, count: int, tokens: list[str], per_account: int
) -> tuple[subprocess.Popen, str]:
    load = subprocess.Popen(
        [sys.executable, "-m", "app.bench.observer_load", server.ws, str(count), str(per_account)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    assert load.stdin is not None and load.stdout is not None
    load.stdin.write("\n".join(tokens) + "\n\n")
    load.stdin.flush()
    return load, load.stdout.readline().strip()


def _ms(samples: list[float]) -> dict[str, float]:
    values = np.asarray(samples)
    return {
        "p50": float(np.percentile(values, 50)),
        "p99": float(np.percentile(values, 99)),
        "max": float(values.max()),
    }


def measure(observers: int, folder: Path, presses: int, per_account_cap: int) -> dict[str, Any]:
    """One run with ``observers`` observing sockets."""
    server = start_server(folder / f"observers-{observers}")
    load = None
    try:
        admin = server.login()
        per_account = min(SOCKETS_PER_ACCOUNT, per_account_cap)
        accounts = -(-observers // per_account) if observers else 0
        tokens = _accounts(server, admin, accounts)
        ready = "ready 0 0"
        if observers:
            load, ready = _open_observers(server, observers, tokens, per_account)
        operator = ConsoleClient(server.ws, token=admin)
        operator.take_control()
        auth = {"Authorization": f"Bearer {admin}"}
        estop_ms, shown_ms, health_ms = [], [], []
        httpx.post(server.http + "/api/diagnostics/loop/reset", headers=auth)
        first_state = len(operator.states)
        started = time.monotonic()
        with httpx.Client(base_url=server.http, headers=auth, timeout=10) as client:
            for _ in range(presses):
                operator.set_input(deadman=False)
                time.sleep(0.05)
                operator.set_input(deadman=True, x=0.3)
                time.sleep(0.1)
                began = time.perf_counter()
                client.post("/api/estop").raise_for_status()
                estop_ms.append((time.perf_counter() - began) * 1000.0)
                operator.wait_for(lambda s: s["mode"] == "estop", timeout=5)
                shown_ms.append((time.perf_counter() - began) * 1000.0)
                began = time.perf_counter()
                client.get("/api/health").raise_for_status()
                health_ms.append((time.perf_counter() - began) * 1000.0)
                client.post("/api/estop/reset").raise_for_status()
                time.sleep(0.1)
            timing = client.get("/api/diagnostics/loop").json()
        operator_rate = (len(operator.states) - first_state) / (time.monotonic() - started)
        operator.close()
        received: dict[str, Any] = {}
        if load is not None:
            assert load.stdin is not None and load.stdout is not None
            load.stdin.close()
            received = json.loads(load.stdout.readline())
            load.wait(timeout=30)
    finally:
        if load is not None and load.poll() is None:
            load.kill()
        server.stop()
    _, opened, refused = ready.split()
    return {
        "observers": observers,
        "accounts": accounts,
        "opened": int(opened),
        "refused": int(refused),
        "estop_ms": _ms(estop_ms),
        "estop_shown_ms": _ms(shown_ms),
        "health_ms": _ms(health_ms),
        "operator_states_per_s": operator_rate,
        "observer_states_per_s_min": received.get("states_per_s_min"),
        "observer_states_per_s_mean": received.get("states_per_s_mean"),
        "observer_closes": received.get("closes", {}),
        "tick_p99_ms": timing["compute_p99_ms"],
        "late_ratio": timing["late_ratio"],
    }


def report(runs: list[dict[str, Any]]) -> None:
    """Print the runs as a table, with each run's ratio against the first (the baseline)."""
    from rich.console import Console
    from rich.table import Table

    table = Table(title="E-stop and health against observing websockets (ms)")
    for column in (
        "observers",
        "accounts",
        "refused",
        "e-stop p50",
        "e-stop max",
        "shown p50",
        "shown max",
        "health p50",
        "health max",
        "operator states/s",
        "observer states/s",
        "tick p99",
        "late",
    ):
        table.add_column(column, justify="right")
    for r in runs:
        table.add_row(
            str(r["observers"]),
            str(r["accounts"]),
            str(r["refused"]),
            f"{r['estop_ms']['p50']:.1f}",
            f"{r['estop_ms']['max']:.1f}",
            f"{r['estop_shown_ms']['p50']:.1f}",
            f"{r['estop_shown_ms']['max']:.1f}",
            f"{r['health_ms']['p50']:.1f}",
            f"{r['health_ms']['max']:.1f}",
            f"{r['operator_states_per_s']:.1f}",
            "-" if r["observer_states_per_s_mean"] is None else f"{r['observer_states_per_s_mean']:.1f}",
            f"{r['tick_p99_ms']:.3f}",
            f"{100 * r['late_ratio']:.2f}%",
        )
    Console(width=170).print(table)
    base = runs[0]
    for r in runs[1:]:
        print(
            f"{r['observers']} observers against {base['observers']}: e-stop p50 "
            f"{r['estop_ms']['p50'] / base['estop_ms']['p50']:.2f}×, max "
            f"{r['estop_ms']['max'] / base['estop_ms']['max']:.2f}×; health p50 "
            f"{r['health_ms']['p50'] / base['health_ms']['p50']:.2f}×"
        )
    print(
        "e-stop: POST /api/estop to its answer; shown: to the operator's websocket state "
        "saying estop; observers are opened by a load generator on this machine"
    )
