"""``learning-camera bench service``: the real server under one operator and one observer.

For each control rate the service runs as its own process (as ``learning-camera serve``);
a scripted operator streams input at 50 Hz with the deadman held, jogging the GR around a
circle and correcting the zoom now and then, while a second connection observes. Measured:
the loop's own tick compute time (p50, p99) and share of late ticks, from
``GET /api/diagnostics/loop``, and the websocket round trip from sending input ``seq`` to
receiving its ``ack`` (p50, p99) at the operator. Baselines in the same run: the bare
websocket round trip on the same connection (a ping answered by the server's websocket
layer with a pong, without the control loop), and each arrangement asked for against the
first: the control core in its own process (the default) or in a thread of the web server
(``--control``), sleeping or spinning between ticks (``--wait``), pinned to a CPU or not
(``--control-cpu``).
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
import time
from pathlib import Path
from typing import Any

import httpx
import numpy as np

from app.bench.console_client import ConsoleClient
from app.bench.control_bench import time_steps
from app.bench.server_process import start_server
from app.bench.timing import percentiles_ms
from app.bench.video_receiver import VideoReceiver
from app.scheduling.cpu_affinity import pin_process, usable_cpus

VIDEO_SOURCE = "lavfi:testsrc2=size=640x480:rate=30"  # --video: the camera of the runs with video
FLOOR_STEPS = 2000  # control steps run back to back in this process: the machine's floor


def _arrangement(run: dict) -> str:
    pinned = "any CPU" if run["control_cpu"] is None else f"CPU {run['control_cpu']}"
    return f"{run['control']}/{pinned}/{run['wait']}"


def _keep_clients_off(control_cpus: set[int]) -> None:
    """Keep this bench's clients off the control process's CPUs, as consoles on other
    machines would be (none named: leave them)."""
    if control_cpus and (others := usable_cpus() - control_cpus):
        pin_process(others)


def _cpu_choice(text: str) -> int | None:
    """``--control-cpu`` values: a CPU number, or ``any`` for no pinning."""
    if text == "any":
        return None
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"a CPU number or 'any', not {text!r}") from None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of this benchmark."""
    parser.add_argument("--seconds", type=float, default=20.0, help="measured time per rate")
    parser.add_argument("--rates", type=float, nargs="+", default=[100.0, 250.0])
    parser.add_argument(
        "--control",
        nargs="+",
        choices=("process", "thread"),
        default=["process", "thread"],
        help="where the control core runs (LCP_CONTROL_PROCESS)",
    )
    parser.add_argument(
        "--wait",
        nargs="+",
        choices=("sleep", "spin"),
        default=["sleep"],
        help="how the loop waits between ticks (LCP_CONTROL_WAIT; spin only with a --control-cpu)",
    )
    parser.add_argument(
        "--control-cpu",
        nargs="+",
        default=[None],
        type=_cpu_choice,
        help="LCP_CONTROL_CPU of the control process, or 'any' (unpinned); "
        "this bench's clients keep off every CPU named, as consoles on other "
        "machines would",
    )
    parser.add_argument(
        "--realtime-priority",
        type=int,
        default=0,
        help="LCP_CONTROL_REALTIME_PRIORITY of the served loop (0: off)",
    )
    parser.add_argument(
        "--observers",
        type=int,
        nargs="+",
        metavar="N",
        help="instead: the e-stop and health latency against N observing websockets each "
        "(0 first, as the baseline; app/bench/observer_bench.py)",
    )
    parser.add_argument("--presses", type=int, default=30, help="e-stops per --observers run")
    parser.add_argument(
        "--record",
        action="store_true",
        help="instead: each rate with the session recording off and on (LCP_RECORDING), "
        "alternately, in the default arrangement",
    )
    parser.add_argument(
        "--video",
        action="store_true",
        help="instead: each rate without a camera and with one (640x480 @ 30 fps, one console "
        "receiving it over WebRTC), alternately, in the default arrangement",
    )
    parser.add_argument(
        "--rounds",
        type=int,
        default=2,
        help="--record, --video: pairs of runs (off, then on) per rate",
    )


def _measure(
    rate: float,
    seconds: float,
    folder: Path,
    control: str,
    wait: str,
    priority: int,
    cpu: int | None,
    record: bool | None = None,
    video: bool | None = None,
) -> dict[str, Any]:
    pinned = {"LCP_CONTROL_CPU": str(cpu)} if cpu is not None else {}
    if record is not None:
        pinned["LCP_RECORDING"] = str(record).lower()
    if video:
        pinned["LCP_CAMERA_SOURCE"] = VIDEO_SOURCE
        # The scripted operator watches no screen: its input says nothing of the video.
        pinned["LCP_VIDEO_HALT_MS"] = "0"
    # A data folder of its own per run: none starts with memories another run taught.
    run_folder = (
        folder / f"{control}-cpu{'any' if cpu is None else cpu}-{wait}-{rate:g}-rec{record}-video{video}"
    )
    server = start_server(
        run_folder,
        environment=pinned,
        LCP_CONTROL_RATE_HZ=str(rate),
        LCP_CONTROL_PROCESS=str(control == "process").lower(),
        LCP_CONTROL_WAIT=wait,
        LCP_CONTROL_REALTIME_PRIORITY=str(priority),
    )
    try:
        token = server.login()
        viewer = VideoReceiver(server.http, token) if video else None
        if viewer is not None:
            viewer.start()  # a console receiving the camera, decoding every frame
        operator = ConsoleClient(server.ws, token=token)
        connected_at = time.monotonic()  # the operator's session (and its recording) begins
        observer = ConsoleClient(server.ws, token=token, stream=False)
        operator.set_input(deadman=False)
        operator.wait_for(lambda s: s["halt_reason"] == "deadman released")
        operator.set_input(deadman=True)
        operator.wait_for(lambda s: s["mode"] == "running")
        time.sleep(1.0)
        auth = {"Authorization": f"Bearer {token}"}
        httpx.post(server.http + "/api/diagnostics/loop/reset", headers=auth)
        first_ack = len(operator.ack_times)
        start = time.monotonic()
        while (elapsed := time.monotonic() - start) < seconds:
            phase = 2 * math.pi * elapsed / 8.0
            zoom = -1.0 if int(elapsed) % 6 == 0 else (1.0 if int(elapsed) % 6 == 3 else 0.0)
            operator.set_input(deadman=True, x=0.4 * math.cos(phase), y=0.4 * math.sin(phase), zoom=zoom)
            time.sleep(0.02)
        timing = httpx.get(server.http + "/api/diagnostics/loop", headers=auth).json()
        rtt = np.array(
            [
                (t - operator.sent_at[seq]) * 1000.0
                for seq, t in operator.ack_times[first_ack:]
                if seq in operator.sent_at
            ]
        )
        pings = []
        for _ in range(200):
            began = time.perf_counter()
            operator.ws.ping().wait(timeout=5)
            pings.append((time.perf_counter() - began) * 1000.0)
            time.sleep(0.005)
        mode = operator.state["mode"]
        recording = operator.state.get("recording")
        recorded_s = time.monotonic() - connected_at
        operator.close()
        observer.close()
        video_frames = viewer.frames if viewer is not None else None
        if viewer is not None:
            viewer.stop()
    finally:
        server.stop()
    return {
        "control": control,
        "wait": wait,
        "control_cpu": cpu,
        "rate_hz": rate,
        "tick_p50_ms": timing["compute_p50_ms"],
        "tick_p99_ms": timing["compute_p99_ms"],
        "tick_cpu_p50_ms": timing["compute_cpu_p50_ms"],
        "tick_cpu_p99_ms": timing["compute_cpu_p99_ms"],
        "late_ratio": timing["late_ratio"],
        "ticks": timing["ticks"],
        "rtt_p50_ms": float(np.percentile(rtt, 50)),
        "rtt_p99_ms": float(np.percentile(rtt, 99)),
        "acks": int(rtt.size),
        "ping_p50_ms": float(np.percentile(pings, 50)),
        "ping_p99_ms": float(np.percentile(pings, 99)),
        "mode_at_end": mode,
        "recording": record,
        "recording_bytes": recording["bytes"] if recording else None,
        "recording_dropped": recording["dropped"] if recording else None,
        "recorded_s": recorded_s,
        "video": video,
        "video_frames_received": video_frames,
    }


def run(args: argparse.Namespace) -> int:
    """Measure each rate (or each observer count); print a table or JSON."""
    if args.observers:
        return _run_observers(args)
    if args.record:
        return _run_on_off(args, "record")
    if args.video:
        return _run_on_off(args, "video")
    _keep_clients_off({cpu for cpu in args.control_cpu if cpu is not None})
    floor = percentiles_ms(time_steps(FLOOR_STEPS, max(args.rates))[0])
    with tempfile.TemporaryDirectory() as folder:
        runs = [
            _measure(rate, args.seconds, Path(folder), control, wait, args.realtime_priority, cpu)
            for rate in args.rates
            for control in args.control
            for cpu in args.control_cpu
            for wait in args.wait
            if (control == "process" or cpu is None) and (wait == "sleep" or cpu is not None)
        ]
    if args.json:
        print(
            json.dumps({"runs": runs, "floor_step_p50_ms": floor["p50"], "floor_step_p99_ms": floor["p99"]})
        )
        return 0
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"Service: one operator at 50 Hz and one observer, {args.seconds:g} s each")
    columns = (
        "core",
        "pinned",
        "wait",
        "Hz",
        "ticks",
        "tick p50",
        "tick p99",
        "on-CPU p50",
        "on-CPU p99",
        "late",
        "RTT p50",
        "RTT p99",
        "p99/period",
        "ping p50",
        "ping p99",
    )
    for column in columns:
        table.add_column(column, justify="right")
    for r in runs:
        period = 1000.0 / r["rate_hz"]
        pinned = "no" if r["control_cpu"] is None else f"CPU {r['control_cpu']}"
        table.add_row(
            r["control"],
            pinned,
            r["wait"],
            f"{r['rate_hz']:g}",
            str(r["ticks"]),
            f"{r['tick_p50_ms']:.3f}",
            f"{r['tick_p99_ms']:.3f}",
            f"{r['tick_cpu_p50_ms']:.3f}",
            f"{r['tick_cpu_p99_ms']:.3f}",
            f"{100 * r['late_ratio']:.2f}%",
            f"{r['rtt_p50_ms']:.2f}",
            f"{r['rtt_p99_ms']:.2f}",
            f"{r['rtt_p99_ms'] / period:.2f}",
            f"{r['ping_p50_ms']:.2f}",
            f"{r['ping_p99_ms']:.2f}",
        )
    Console(width=170).print(table)
    print(
        "times in ms; on-CPU: the loop thread's own CPU time per tick (tick minus waits for "
        "the GIL or the CPU); RTT: input seq → its ack; ping: websocket ping → pong "
        "(baseline); core: the control core in its own process or in a thread of the web "
        "server; wait: sleep or spin between ticks (LCP_CONTROL_WAIT)"
    )
    for rate in args.rates:
        same_rate = [r for r in runs if r["rate_hz"] == rate]
        baseline = same_rate[0]
        for r in same_rate[1:]:
            print(
                f"{rate:g} Hz, {_arrangement(r)} against {_arrangement(baseline)}: tick p99 "
                f"{r['tick_p99_ms'] / baseline['tick_p99_ms']:.2f}×, RTT p99 "
                f"{r['rtt_p99_ms'] / baseline['rtt_p99_ms']:.2f}×, late "
                f"{r['late_ratio'] * 100:.2f}% against {baseline['late_ratio'] * 100:.2f}%"
            )
    print(
        f"floor, the same control step run back to back in this process "
        f"({FLOOR_STEPS} steps, before the runs): p50 {floor['p50']:.3f} ms, "
        f"p99 {floor['p99']:.3f} ms; no wait between ticks makes a tick faster than this"
    )
    best = min(r["tick_p99_ms"] for r in runs)
    print(f"best tick p99 / floor p99: {best / floor['p99']:.2f}×")
    return 0


def _run_observers(args: argparse.Namespace) -> int:
    from app.bench import observer_bench
    from app.settings import Settings

    cap = Settings().max_sockets_per_operator
    with tempfile.TemporaryDirectory() as folder:
        runs = [observer_bench.measure(n, Path(folder), args.presses, cap) for n in args.observers]
    if args.json:
        print(json.dumps({"observer_runs": runs}))
    else:
        observer_bench.report(runs)
    return 0


def _run_on_off(args: argparse.Namespace, feature: str) -> int:
    """Each rate with ``feature`` (``record``: the session recording; ``video``: a camera and
    one console receiving it) off, then on, ``--rounds`` times (alternately), in the
    arrangement of the one ``--control-cpu`` (unpinned by default).

    The summary's ratio is the median of the on runs' tick p99 over the median of the off
    runs'; each pair's own ratio (an off run and the on run just after it) is listed too, to
    show how far one pair alone may be off on a shared machine.
    """
    if args.rounds < 1:
        raise SystemExit("--rounds must be at least 1")
    if len(args.control_cpu) != 1:
        raise SystemExit(f"--{feature} takes one --control-cpu (a CPU number, or any)")
    cpu = args.control_cpu[0]
    _keep_clients_off(set() if cpu is None else {cpu})
    flag = "recording" if feature == "record" else "video"
    with tempfile.TemporaryDirectory() as folder:
        runs = [
            {
                **_measure(
                    rate,
                    args.seconds,
                    Path(folder) / f"round{round_}",
                    "process",
                    "sleep",
                    0,
                    cpu,
                    **{feature: on},
                ),
                "round": round_,
            }
            for rate in args.rates
            for round_ in range(1, args.rounds + 1)
            for on in (False, True)
        ]
    summary = []
    for rate in args.rates:
        off = [r for r in runs if r["rate_hz"] == rate and not r[flag]]
        on = [r for r in runs if r["rate_hz"] == rate and r[flag]]
        p99_off = float(np.median([r["tick_p99_ms"] for r in off]))
        p99_on = float(np.median([r["tick_p99_ms"] for r in on]))
        row: dict[str, Any] = {
            "rate_hz": rate,
            "tick_p99_off_ms": p99_off,
            "tick_p99_on_ms": p99_on,
            "tick_p99_ratio": p99_on / p99_off,
            "tick_p99_pair_ratios": [
                b["tick_p99_ms"] / a["tick_p99_ms"] for a, b in zip(off, on, strict=True)
            ],
            "late_off": float(np.mean([r["late_ratio"] for r in off])),
            "late_on": float(np.mean([r["late_ratio"] for r in on])),
        }
        if feature == "record":
            per_hour = float(np.median([r["recording_bytes"] / r["recorded_s"] * 3600 for r in on]))
            row["dropped"] = int(sum(r["recording_dropped"] or 0 for r in on))
            row["recording_mb_per_hour"] = per_hour / 1e6
        else:
            row["video_frames_received"] = [r["video_frames_received"] for r in on]
        summary.append(row)
    if args.json:
        print(json.dumps({f"{feature}_runs": runs, f"{feature}_summary": summary}))
        return 0
    for row in summary:
        extra = (
            f"{row['dropped']} samples dropped; {row['recording_mb_per_hour']:.0f} MB per hour"
            if feature == "record"
            else f"video frames received per run {row['video_frames_received']}"
        )
        print(
            f"{row['rate_hz']:g} Hz: tick p99 {row['tick_p99_off_ms']:.3f} ms off, "
            f"{row['tick_p99_on_ms']:.3f} ms on ({row['tick_p99_ratio']:.2f}×); late "
            f"{100 * row['late_off']:.2f}% off, {100 * row['late_on']:.2f}% on; {extra}"
        )
    what = "LCP_RECORDING, the operator's session" if feature == "record" else f"{VIDEO_SOURCE}, one viewer"
    where = "unpinned" if cpu is None else f"the control process on CPU {cpu}, the rest off it"
    print(f"medians of {args.rounds} alternating pairs of runs, {where}; on: {what}")
    return 0
