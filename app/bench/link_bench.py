"""``learning-camera bench link``: driving over emulated Internet lines.

A real ``serve`` (the simulated cell) and a console (:mod:`app.bench.link_console`) that
drives the GR back and forth with the deadman held, over each line in turn: its websocket
through a loopback proxy that delays each direction and holds the stream as a TCP
retransmission does, and its WebRTC input channel through a UDP relay that delays and
drops datagrams. Per line: the holds (input late, motion resumed on its own), the halts
and deadman re-presses, the input's age at the service, and the GR's distance against the
direct line's. One row, ``websocket only, halt policy``, is today's line with the old rule
(every late input halts: ``LCP_INPUT_RESUME_MS=0``), the baseline measured in the same run.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import tempfile
from pathlib import Path
from typing import Any

from app.bench.link_console import Drive, Line, LinkConsole
from app.bench.server_process import ServerProcess, start_server

#: The lines, in order: the first is the direct one the others' distances are measured by.
LINES = (
    Line("direct"),
    Line("25 ± 8 ms", delay_ms=25.0, jitter_ms=8.0),
    Line("25 ± 8 ms, 250 ms hold every 5 s, websocket only", 25.0, 8.0, 5.0, 250.0, channel=False),
    Line("25 ± 8 ms, 250 ms hold every 5 s, websocket + channel 2 % loss", 25.0, 8.0, 5.0, 250.0, 0.02),
)
#: The baseline: the held websocket line with every late input a halt, as before.
BASELINE = Line(
    "25 ± 8 ms, 250 ms hold every 5 s, websocket only, halt policy", 25.0, 8.0, 5.0, 250.0, channel=False
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``bench link``."""
    parser.add_argument("--seconds", type=float, default=60.0, help="how long to drive on each line [s]")


async def drive_line(server: ServerProcess, token: str, line: Line, seconds: float) -> Drive:
    """Drive over ``line`` for ``seconds`` with ``token``'s session."""
    console = LinkConsole(server.http, server.port, token, line)
    try:
        await console.open()
        return await console.drive(seconds)
    finally:
        await console.close()


def _row(line: Line, drive: Drive, direct_m: float) -> dict[str, Any]:
    return {
        **line.as_json(),
        "seconds": round(drive.seconds, 1),
        "holds": drive.holds,
        "halts": drive.halts,
        "rearms": drive.rearms,
        "input_age_p50_ms": round(drive.percentile(0.5), 1),
        "input_age_p99_ms": round(drive.percentile(0.99), 1),
        "travelled_m": round(drive.travelled_m, 3),
        "travelled_ratio": round(drive.travelled_m / direct_m, 3) if direct_m > 0 else None,
        "halt_reasons": sorted(set(drive.halt_reasons)),
    }


def measure(seconds: float) -> list[dict[str, Any]]:
    """Every line (and the baseline, on a server of its own settings), in one run."""
    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory() as folder:
        runs: tuple[tuple[tuple[Line, ...], dict[str, str]], ...] = (
            (LINES, {}),
            ((BASELINE,), {"LCP_INPUT_RESUME_MS": "0"}),
        )
        for lines, environment in runs:
            server = start_server(Path(folder) / f"data-{len(rows)}", timeout=120.0, environment=environment)
            try:
                token = server.login()
                for line in lines:
                    drive = asyncio.run(drive_line(server, token, line, seconds))
                    direct_m = drive.travelled_m if not rows else rows[0]["travelled_m"]
                    rows.append(_row(line, drive, direct_m))
            finally:
                server.stop()
    return rows


def run(args: argparse.Namespace) -> int:
    """Drive over each line; print the table (JSON with --json)."""
    rows = measure(args.seconds)
    if args.json:
        print(json.dumps({"lines": rows, "load_average": [round(v, 2) for v in os.getloadavg()]}))
        return 0
    print(f"{'line':<66} {'holds':>5} {'halts':>5} {'rearms':>6} {'age p50/p99 ms':>15} {'travelled':>9}")
    for row in rows:
        ages = f"{row['input_age_p50_ms']:.0f} / {row['input_age_p99_ms']:.0f}"
        print(
            f"{row['link']:<66} {row['holds']:>5} {row['halts']:>5} {row['rearms']:>6} {ages:>15} "
            f"{row['travelled_ratio']:>9.2f}"
        )
    return 0
