"""``learning-camera bench console``: the default console with both 3D views, in headless
Chromium, driven with an emulated gamepad (:mod:`app.bench.console_drive`) against a real
``serve``; prints the input age at the service, the halts, the views' frame rates and the
CPU each process took, and which targets of a drivable console were met (needs Debian's
Chromium and Playwright)."""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

from app.bench.console_page import CHROMIUM, CHROMIUM_ARGS
from app.bench.server_process import start_server


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``bench console``."""
    parser.add_argument("--seconds", type=float, default=60.0, help="how long to drive [s]")


def run(args: argparse.Namespace) -> int:
    """Drive the console for ``args.seconds``; print the figures (JSON with ``--json``)."""
    from playwright.sync_api import sync_playwright

    from app.bench.console_drive import MAX_INPUT_AGE_P99_MS, MIN_VIEW_FPS, drive_console

    if not Path(CHROMIUM).exists():
        print(f"learning-camera bench console: {CHROMIUM} not found (apt-get install chromium)")
        return 2
    with tempfile.TemporaryDirectory() as folder:
        server = start_server(Path(folder) / "data", timeout=120.0)
        try:
            with sync_playwright() as playwright:
                browser = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
                try:
                    drive = drive_console(browser, server, args.seconds)
                finally:
                    browser.close()
        finally:
            server.stop()
    missed = drive.missed_targets()
    figures = {
        **drive.figures,
        "targets": {"input_age_p99_ms": MAX_INPUT_AGE_P99_MS, "view_fps": MIN_VIEW_FPS},
        "missed_targets": missed,
    }
    if args.json:
        print(json.dumps(figures))
        return 0
    print(
        f"console driven {figures['drive_s']:g} s: input age p50 {figures['input_age_p50_ms']:g} ms, "
        f"p99 {figures['input_age_p99_ms']:g} ms, max {figures['input_age_max_ms']:g} ms; views "
        f"{figures['cell_view_fps']:g} / {figures['camera_view_fps']:g} fps; halts {figures['halts']}; "
        f"load {figures['load_average']}"
    )
    print("targets missed: " + (", ".join(missed) if missed else "none"))
    return 0
