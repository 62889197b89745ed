"""The ``learning-camera`` command: serve the console, run benchmarks and experiments.

Each sub-command lives in the module that owns the work; this file only wires
argument parsing to them, importing the heavy modules lazily so that
``learning-camera --help`` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import os
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from app.settings import Settings

# Small matrices everywhere: BLAS threads only add latency, and slow every later small
# numpy call after one large threaded operation (docs/performance.md, "BLAS threads").
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

#: ``bench`` targets: name -> (module, one-line description). Each module has
#: ``add_arguments(parser)`` and ``run(args) -> int``.
BENCHMARKS: dict[str, tuple[str, str]] = {
    "control": ("app.bench.control_bench", "one control step of both robots"),
    "mran": ("app.bench.mran_bench", "M-RAN accuracy and speed against k-NN baselines"),
    "service": ("app.bench.service_bench", "the real server: tick time, late ticks, round trip"),
    "scene": ("app.bench.scene_bench", "3D scene thread CPU share at 30 Hz, one browser"),
    "rsi": ("app.bench.rsi_bench", "KUKA RSI drivers answering simulated controllers"),
    "console": ("app.bench.console_bench", "the console with its 3D views driven in Chromium"),
    "video": ("app.bench.video_bench", "the camera video in the console: latency and frame rate"),
    "link": ("app.bench.link_bench", "driving over emulated Internet lines: holds, re-presses, distance"),
}


#: The packages of the ``research`` extra that only ``bench`` and ``experiment`` need (its
#: ``rich`` comes with viser anyway).
RESEARCH_PACKAGES = frozenset({"river", "matplotlib", "playwright"})

#: ``experiment`` names: name -> (module, one-line description); same module contract.
EXPERIMENTS: dict[str, tuple[str, str]] = {
    "paper": ("app.experiments.paper_experiment", "the paper's section 5: Tables 2 and 3, Fig. 6"),
    "operators": ("app.experiments.operator_study", "simulated operators, learners compared"),
    "visibility": ("app.experiments.visibility_experiment", "the tool in sight, avoidance on/off"),
}


def build_parser() -> argparse.ArgumentParser:
    """Build the argument parser of the ``learning-camera`` command."""
    parser = argparse.ArgumentParser(
        prog="learning-camera",
        description="Learning camera platform for remote operations with industrial robots.",
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    serve = commands.add_parser(
        "serve",
        help="serve the console with the simulated cell",
        description="Serve the operator console and the control loop (simulated cell).",
        epilog=_settings_epilog(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    serve.add_argument("--host", help="address to listen on (overrides LCP_HOST)")
    serve.add_argument("--port", type=int, help="port to listen on (overrides LCP_PORT)")
    serve.add_argument("--ssl-certfile", help="serve https with this certificate (PEM)")
    serve.add_argument("--ssl-keyfile", help="the certificate's private key (PEM)")

    operators = commands.add_parser("operators", help="manage operator accounts")
    actions = operators.add_subparsers(dest="action", required=True, metavar="ACTION")
    add = actions.add_parser("add", help="add an operator (password: prompt or LCP_NEW_PASSWORD)")
    add.add_argument("name")
    add.add_argument("--admin", action="store_true", help="give the admin role")
    actions.add_parser("list", help="list the operators")
    remove = actions.add_parser("remove", help="remove an operator and their memories")
    remove.add_argument("name")

    database = commands.add_parser("db", help="database maintenance")
    db_actions = database.add_subparsers(dest="action", required=True, metavar="ACTION")
    db_actions.add_parser("upgrade", help="migrate the database to the newest schema")

    replay = commands.add_parser(
        "replay",
        help="check a session recording's corrections against its memory, or play it back",
        description="Run a recording's corrections through Algorithm 1's learning from the memory "
        "its session started with, and say whether that ends at the memory it ended with "
        "(docs/recordings.md). Exit code 0: it does; 1: it does not; 2: not a readable recording. "
        "With --scene, play the session back in a 3D scene in the browser instead, until Ctrl-C.",
    )
    replay.add_argument("file", help="an MCAP session recording")
    replay.add_argument("--json", action="store_true", help="print the result as JSON")
    replay.add_argument(
        "--scene", action="store_true", help="play the session back in a viser scene (a browser page)"
    )
    replay.add_argument("--speed", type=float, default=1.0, help="--scene: playback speed [× real time]")
    replay.add_argument("--host", default="127.0.0.1", help="--scene: the address (loopback only)")
    replay.add_argument("--port", type=int, default=8080, help="--scene: the port (0: any free one)")

    commands.add_parser(
        "rsi-robot", add_help=False, help="a simulated KR C4 speaking RSI to a driver (rehearsals, tests)"
    )

    for command, registry, text in (
        ("bench", BENCHMARKS, "run a benchmark and print its figures"),
        ("experiment", EXPERIMENTS, "reproduce an experiment from the command line"),
    ):
        group = commands.add_parser(command, help=text)
        targets = group.add_subparsers(dest="target", required=True, metavar="NAME")
        for name, (module_name, description) in registry.items():
            # Options specific to one target are added by its module (add_arguments).
            target = targets.add_parser(name, help=description, description=description, add_help=False)
            target.set_defaults(module=module_name)
    return parser


def _settings_epilog() -> str:
    from app.settings import settings_help

    return settings_help()


def serve(host: str | None, port: int | None, certfile: str | None = None, keyfile: str | None = None) -> int:
    """Run uvicorn with the app until interrupted."""
    import uvicorn
    from pydantic import ValidationError

    from app.api.header_deadline import header_deadline_protocol
    from app.main import create_app
    from app.settings import Settings

    overrides: dict[str, Any] = {k: v for k, v in (("host", host), ("port", port)) if v is not None}
    try:
        settings = Settings(**overrides)
    except ValidationError as error:
        print(f"learning-camera: invalid settings:\n{error}")
        return 2
    settings.data_dir.mkdir(parents=True, exist_ok=True)
    scheme = "https" if certfile else "http"
    print(f"Learning camera console on {scheme}://{settings.host}:{settings.port}/", flush=True)
    uvicorn.run(
        create_app(settings),
        host=settings.host,
        port=settings.port,
        ws_max_size=16 * settings.max_message_bytes,
        http=header_deadline_protocol(settings.header_timeout_s),
        log_level="info",
        ssl_certfile=certfile,
        ssl_keyfile=keyfile,
        **forwarding_options(settings),
    )
    return 0


def forwarding_options(settings: Settings) -> dict[str, Any]:
    """uvicorn's proxy options from ``LCP_TRUSTED_PROXIES``.

    uvicorn believes ``X-Forwarded-For`` from 127.0.0.1 unless told otherwise, so that any
    local process, or any client behind a local proxy that passes the header on, could
    choose the address the login limiter sees. Here the header is read only when it
    comes from a proxy named in the setting (the client then is the last address in it
    that is not such a proxy), and not at all when the setting is empty.
    """
    proxies = list(settings.trusted_proxies)
    return {"proxy_headers": bool(proxies), "forwarded_allow_ips": proxies}


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``learning-camera`` command; returns the process exit code."""
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if args.command == "serve":
        if extra:
            parser.error(f"unrecognized arguments: {' '.join(extra)}")
        return serve(args.host, args.port, args.ssl_certfile, args.ssl_keyfile)
    if args.command in ("operators", "db"):
        if extra:
            parser.error(f"unrecognized arguments: {' '.join(extra)}")
        from app.accounts import operator_commands as ops
        from app.settings import Settings

        settings = Settings()
        if args.command == "db":
            return _upgrade_database(settings)
        if args.action == "add":
            return ops.add_operator(settings, args.name, args.admin)
        if args.action == "list":
            return ops.list_operators(settings)
        return ops.remove_operator(settings, args.name)
    if args.command == "replay":
        if extra:
            parser.error(f"unrecognized arguments: {' '.join(extra)}")
        if args.scene:
            if args.json:
                parser.error("--json and --scene do not go together")
            return _play_back(args.file, args.host, args.port, args.speed)
        return _replay(args.file, args.json)
    if args.command == "rsi-robot":
        sub = argparse.ArgumentParser(
            prog="learning-camera rsi-robot",
            description="A simulated KR C4 on RSI: sends a <Rob> packet every cycle to a driver and "
            "monitors the setpoints it answers (robots/cell.toml's limits), for rehearsals and tests.",
        )
        _rsi_robot_arguments(sub)
        return _run_rsi_robot(sub.parse_args(extra))
    if args.command in ("bench", "experiment"):
        try:
            module = importlib.import_module(args.module)
        except ModuleNotFoundError as error:
            if error.name not in RESEARCH_PACKAGES:
                raise
            print(
                f"learning-camera {args.command} needs the research extras ({error.name} is "
                f"missing): pip install 'learning-camera[research]'"
            )
            return 2
        sub = argparse.ArgumentParser(
            prog=f"learning-camera {args.command} {args.target}",
            description=(module.__doc__ or "").strip().splitlines()[0],
        )
        sub.add_argument("--json", action="store_true", help="print the results as JSON")
        module.add_arguments(sub)
        return int(module.run(sub.parse_args(extra)))
    parser.error(f"unknown command {args.command!r}")
    return 2


def _replay(file: str, as_json: bool) -> int:
    import json
    from pathlib import Path

    from app.recording.replay import ReplayError, replay

    try:
        result = replay(Path(file))
    except ReplayError as error:
        print(f"learning-camera replay: {error}")
        return 2
    if as_json:
        print(json.dumps(result.as_json()))
    else:
        verdict = "matches" if result.matches else "does NOT match"
        print(
            f"{result.corrections} corrections from revision {result.start_revision} to "
            f"{result.end_revision}: the replayed memory {verdict} the recorded one "
            f"(largest difference {result.max_difference:.3g})"
        )
        for first, last in result.gaps:
            print(f"revisions {first}..{last} are not in this recording (another cell taught them)")
    return 0 if result.matches else 1


def _play_back(file: str, host: str, port: int, speed: float) -> int:
    """``replay FILE --scene``: serve the session's playback until interrupted."""
    import signal
    import threading
    from pathlib import Path

    from app.kinematics import KinematicsError
    from app.recording.session_reader import SessionReadError, read_session
    from app.scene.session_playback import PlaybackError, SessionPlayback

    try:
        playback = SessionPlayback(read_session(Path(file)), host=host, port=port, speed=speed)
        playback.start()
    except (SessionReadError, PlaybackError, KinematicsError, OSError) as error:
        print(f"learning-camera replay: {error}")
        return 2
    session = playback.session
    print(
        f"playing {Path(file).name} ({session.duration_s:.1f} s, {len(session.events)} events) at "
        f"{speed:g}x on http://{host}:{playback.port}/ (Ctrl-C ends it)",
        flush=True,
    )
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        stop.wait()
    except KeyboardInterrupt:
        pass
    finally:
        playback.stop()
    return 0


def _rsi_robot_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``learning-camera rsi-robot``."""
    parser.add_argument("--port", type=int, required=True, help="the driver's RSI port")
    parser.add_argument("--host", default="127.0.0.1", help="the driver's address")
    parser.add_argument(
        "--cycle-ms", type=int, choices=(4, 12), default=4, help="RSI cycle: 4 (#IPO_FAST) or 12 (#IPO)"
    )
    parser.add_argument(
        "--external-axes",
        type=int,
        choices=(0, 3),
        default=0,
        help="3: the GR with its gantry as E1..E3 (start and limits of the GR)",
    )
    parser.add_argument(
        "--start",
        type=lambda text: [float(v) for v in text.split(",")],
        help="start pose A1..A6[,E1..E3] [deg, mm] (default: the cell's ready/home)",
    )
    parser.add_argument("--ipoc-start", type=int, default=0, help="first IPOC")
    parser.add_argument("--timeout", type=int, default=100, help="late answers before RSI stops")
    parser.add_argument("--sen-type", default="ImFree", help="SENTYPE the answers must carry")
    parser.add_argument("--seconds", type=float, default=0.0, help="stop after this long (0: never)")
    parser.add_argument(
        "--lag-cycles", type=int, default=3, help="cycles the actual position (AIPos) lags the setpoint"
    )
    parser.add_argument(
        "--no-monitoring",
        action="store_true",
        help="do not stop RSI on setpoint speed or acceleration beyond the cell's limits",
    )


def _run_rsi_robot(args: argparse.Namespace) -> int:
    """Run a simulated controller until interrupted, RSI stops, or ``--seconds`` pass."""
    import time

    from app.drivers.sim.kr_c4 import simulator_for_cell

    robot = "gr" if args.external_axes == 3 else "fr"
    try:
        simulator = simulator_for_cell(
            robot,
            (args.host, args.port),
            cycle_s=args.cycle_ms / 1000.0,
            start=args.start,
            ipoc_start=args.ipoc_start,
            timeout=args.timeout,
            sen_type=args.sen_type,
            lag_cycles=args.lag_cycles,
            **({"speed_limit": None, "acceleration_limit": None} if args.no_monitoring else {}),
        )
    except ValueError as error:
        print(f"rsi-robot: {error}")
        return 2
    print(
        f"rsi-robot: {robot.upper()} controller sending every {args.cycle_ms} ms to "
        f"{args.host}:{args.port} from {simulator.address[0]}:{simulator.address[1]}",
        flush=True,
    )
    simulator.start()
    end = time.monotonic() + args.seconds if args.seconds > 0 else float("inf")
    try:
        while not simulator.stopped.wait(0.2) and time.monotonic() < end:
            pass
    except KeyboardInterrupt:
        pass
    simulator.stop()
    print(
        f"rsi-robot: {simulator.cycles} cycles, {simulator.late_answers} late answers, "
        f"{'stopped by the sensor' if simulator.clean_stop else simulator.stop_reason or 'running'}",
        flush=True,
    )
    return 1 if simulator.stop_reason else 0


def _upgrade_database(settings: Settings) -> int:
    """``learning-camera db upgrade``: migrate the database to the newest schema."""
    from app.store.database import upgrade

    settings.data_dir.mkdir(parents=True, exist_ok=True)
    upgrade(settings.resolved_database_url)
    print(f"database at head: {settings.resolved_database_url}")
    return 0
