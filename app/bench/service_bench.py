"""``learning-camera bench service``: the real server under one operator and one observer.

For each control rate the service runs as its own process (as ``learning-camera serve``);
a scripted operator streams input at 50 Hz with the deadman held, jogging the GR around a
circle and correcting the zoom now and then, while a second connection observes. Measured:
the loop's own tick compute time (p50, p99) and share of late ticks, from
``GET /api/diagnostics/loop``, and the websocket round trip from sending input ``seq`` to
receiving its ``ack`` (p50, p99) at the operator. Baselines in the same run: the bare
websocket round trip on the same connection (a ping answered by the server's websocket
layer with a pong, without the control loop), and the control core in a thread of the
web server (``LCP_CONTROL_PROCESS=false``) against its own process (the default).
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
import time
from pathlib import Path

import httpx
import numpy as np

from app.bench.console_client import ConsoleClient
from app.bench.server_process import start_server


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of this benchmark."""
    parser.add_argument("--seconds", type=float, default=20.0, help="measured time per rate")
    parser.add_argument("--rates", type=float, nargs="+", default=[100.0, 250.0])
    parser.add_argument("--control", nargs="+", choices=("process", "thread"),
                        default=["process", "thread"],
                        help="where the control core runs (LCP_CONTROL_PROCESS)")
    parser.add_argument("--realtime-priority", type=int, default=0,
                        help="LCP_CONTROL_REALTIME_PRIORITY of the served loop (0: off)")


def _measure(rate: float, seconds: float, folder: Path, control: str,
             priority: int) -> dict[str, float | str]:
    server = start_server(folder / f"{control}-{rate:g}", LCP_CONTROL_RATE_HZ=str(rate),
                          LCP_CONTROL_PROCESS=str(control == "process").lower(),
                          LCP_CONTROL_REALTIME_PRIORITY=str(priority))
    try:
        token = server.login()
        operator = ConsoleClient(server.ws, token=token)
        observer = ConsoleClient(server.ws, token=token, stream=False)
        operator.set_input(deadman=False)
        operator.wait_for(lambda s: s["halt_reason"] == "deadman released")
        operator.set_input(deadman=True)
        operator.wait_for(lambda s: s["mode"] == "running")
        time.sleep(1.0)
        auth = {"Authorization": f"Bearer {token}"}
        httpx.post(server.http + "/api/diagnostics/loop/reset", headers=auth)
        first_ack = len(operator.acks)
        start = time.monotonic()
        while (elapsed := time.monotonic() - start) < seconds:
            phase = 2 * math.pi * elapsed / 8.0
            zoom = -1.0 if int(elapsed) % 6 == 0 else (1.0 if int(elapsed) % 6 == 3 else 0.0)
            operator.set_input(deadman=True, x=0.4 * math.cos(phase), y=0.4 * math.sin(phase),
                               zoom=zoom)
            time.sleep(0.02)
        timing = httpx.get(server.http + "/api/diagnostics/loop", headers=auth).json()
        rtt = np.array([(t - operator.sent_at[seq]) * 1000.0
                        for seq, t in operator.acks[first_ack:] if seq in operator.sent_at])
        pings = []
        for _ in range(200):
            began = time.perf_counter()
            operator.ws.ping().wait(timeout=5)
            pings.append((time.perf_counter() - began) * 1000.0)
            time.sleep(0.005)
        mode = operator.state["mode"]
        operator.close()
        observer.close()
    finally:
        server.stop()
    return {
        "control": control,
        "rate_hz": rate,
        "tick_p50_ms": timing["compute_p50_ms"],
        "tick_p99_ms": timing["compute_p99_ms"],
        "late_ratio": timing["late_ratio"],
        "ticks": timing["ticks"],
        "rtt_p50_ms": float(np.percentile(rtt, 50)),
        "rtt_p99_ms": float(np.percentile(rtt, 99)),
        "acks": int(rtt.size),
        "ping_p50_ms": float(np.percentile(pings, 50)),
        "ping_p99_ms": float(np.percentile(pings, 99)),
        "mode_at_end": mode,
    }


def run(args: argparse.Namespace) -> int:
    """Measure each rate; print a table or JSON."""
    with tempfile.TemporaryDirectory() as folder:
        runs = [_measure(rate, args.seconds, Path(folder), control, args.realtime_priority)
                for rate in args.rates for control in args.control]
    if args.json:
        print(json.dumps({"runs": runs}))
        return 0
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"Service: one operator at 50 Hz and one observer, {args.seconds:g} s each")
    columns = ("core", "Hz", "ticks", "tick p50", "tick p99", "late", "RTT p50", "RTT p99",
               "p99/period", "ping p50", "ping p99")
    for column in columns:
        table.add_column(column, justify="right")
    for r in runs:
        period = 1000.0 / r["rate_hz"]
        table.add_row(r["control"], f"{r['rate_hz']:g}", str(r["ticks"]), f"{r['tick_p50_ms']:.3f}",
                      f"{r['tick_p99_ms']:.3f}", f"{100 * r['late_ratio']:.2f}%",
                      f"{r['rtt_p50_ms']:.2f}", f"{r['rtt_p99_ms']:.2f}",
                      f"{r['rtt_p99_ms'] / period:.2f}", f"{r['ping_p50_ms']:.2f}",
                      f"{r['ping_p99_ms']:.2f}")
    Console(width=150).print(table)
    print("times in ms; RTT: input seq → its ack; ping: websocket ping → pong (baseline); "
          "core: the control core in its own process or in a thread of the web server")
    for rate in args.rates:
        pair = {r["control"]: r for r in runs if r["rate_hz"] == rate}
        if len(pair) == 2:
            print(f"{rate:g} Hz, thread / process: tick p99 "
                  f"{pair['thread']['tick_p99_ms'] / pair['process']['tick_p99_ms']:.2f}×, "
                  f"late {pair['thread']['late_ratio'] * 100:.2f}% / "
                  f"{pair['process']['late_ratio'] * 100:.2f}%")
    return 0
