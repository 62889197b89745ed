"""The ``learning-camera`` command: serve the console, run benchmarks and experiments.

Each sub-command lives in the module that owns the work; this file only wires
argument parsing to them, importing the heavy modules lazily so that
``learning-camera --help`` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
from collections.abc import Sequence

#: ``bench`` targets: name -> (module, one-line description). Each module has
#: ``add_arguments(parser)`` and ``run(args) -> int``.
BENCHMARKS: dict[str, tuple[str, str]] = {
    "control": ("app.bench.control_bench", "one control step of both robots"),
    "mran": ("app.bench.mran_bench", "M-RAN accuracy and speed against k-NN baselines"),
    "service": ("app.bench.service_bench", "the real server: tick time, late ticks, round trip"),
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

    bench = commands.add_parser("bench", help="run a benchmark and print its figures")
    targets = bench.add_subparsers(dest="target", required=True, metavar="TARGET")
    for name, (module_name, description) in BENCHMARKS.items():
        target = targets.add_parser(name, help=description, description=description)
        target.add_argument("--json", action="store_true", help="print the figures as JSON")
        target.set_defaults(module=module_name)
        # Options specific to one benchmark are added by its module when parsed.
        target.set_defaults(_options_from=module_name)
    return parser


def _settings_epilog() -> str:
    from app.settings import settings_help

    return settings_help()


def serve(host: str | None, port: int | None) -> int:
    """Run uvicorn with the app until interrupted."""
    import uvicorn
    from pydantic import ValidationError

    from app.main import create_app
    from app.settings import Settings

    overrides = {k: v for k, v in (("host", host), ("port", port)) if v is not None}
    try:
        settings = Settings(**overrides)
    except ValidationError as error:
        print(f"learning-camera: invalid settings:\n{error}")
        return 2
    settings.data_dir.mkdir(parents=True, exist_ok=True)
    print(f"Learning camera console on http://{settings.host}:{settings.port}/", flush=True)
    uvicorn.run(
        create_app(settings),
        host=settings.host,
        port=settings.port,
        ws_max_size=16 * settings.max_message_bytes,
        log_level="info",
    )
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``learning-camera`` command; returns the process exit code."""
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if args.command == "serve":
        if extra:
            parser.error(f"unrecognized arguments: {' '.join(extra)}")
        return serve(args.host, args.port)
    if args.command == "bench":
        module = importlib.import_module(args.module)
        sub = argparse.ArgumentParser(prog=f"learning-camera bench {args.target}")
        sub.add_argument("--json", action="store_true")
        module.add_arguments(sub)
        options = sub.parse_args([*(["--json"] if args.json else []), *extra])
        return int(module.run(options))
    parser.error(f"unknown command {args.command!r}")
    return 2
