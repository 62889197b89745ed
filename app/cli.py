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
}


def build_parser() -> argparse.ArgumentParser:
    """Build the argument parser of the ``learning-camera`` command."""
    parser = argparse.ArgumentParser(
        prog="learning-camera",
        description="Learning camera platform for remote operations with industrial robots.",
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    bench = commands.add_parser("bench", help="run a benchmark and print its figures")
    targets = bench.add_subparsers(dest="target", required=True, metavar="TARGET")
    for name, (module_name, description) in BENCHMARKS.items():
        target = targets.add_parser(name, help=description, description=description)
        target.add_argument("--json", action="store_true", help="print the figures as JSON")
        target.set_defaults(module=module_name)
        # Options specific to one benchmark are added by its module when parsed.
        target.set_defaults(_options_from=module_name)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``learning-camera`` command; returns the process exit code."""
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if args.command == "bench":
        module = importlib.import_module(args.module)
        sub = argparse.ArgumentParser(prog=f"learning-camera bench {args.target}")
        sub.add_argument("--json", action="store_true")
        module.add_arguments(sub)
        options = sub.parse_args([*(["--json"] if args.json else []), *extra])
        return int(module.run(options))
    parser.error(f"unknown command {args.command!r}")
    return 2
