"""``learning-camera bench scene``: CPU share of the 3D scene thread at 30 Hz.

A real service runs its control loop (100 Hz) while a scripted operator jogs the GR
around a circle with the deadman held and corrects the zoom now and then (so the memory
changes and the field is redrawn). The memory of the live operator and tool holds 200
M-RAN units; one headless Chromium (Debian's, through Playwright) shows the scene. The
figure is the scene thread's CPU time (``time.thread_time()`` in the thread) over the
measured wall time, as a share of one core; target ≤ 0.30. viser's own event-loop
thread, which encodes and sends the messages, is reported beside it from
``/proc/self/task/<tid>/stat``.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import math
import os
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from app.bench.console_page import CHROMIUM, CHROMIUM_ARGS
from app.learning.mran import MRAN
from app.learning.presets import preset_parameters
from app.loop.joystick import JoystickInput
from app.loop.safety import InputSample
from app.runtime.control_port import (
    CoreState,
    ReadTiming,
    ReloadMemory,
    SetControllerConnected,
    SubmitInput,
)
from app.scene import CellScene
from app.scene.scene_admissions import ADMISSION_HEADER
from app.scene.scene_viewer import SceneViewer
from app.service import Service
from app.settings import Settings

INPUT_PERIOD_S = 0.02  # the console's 50 Hz
TARGET_SHARE = 0.30


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of this benchmark."""
    parser.add_argument("--seconds", type=float, default=20.0, help="measured time [s]")
    parser.add_argument("--rate", type=float, default=30.0, help="scene update rate [Hz]")
    parser.add_argument("--units", type=int, default=200, help="M-RAN units in the memory")
    parser.add_argument("--no-browser", action="store_true", help="measure without Chromium")


def teach_units(service: Service, count: int, seed: int = 0) -> None:
    """Give the live operator and tool a network of ``count`` units over the work volume."""
    rng = np.random.default_rng(seed)
    description = service.cell.description
    centres = description.sample_work_points(count, rng)
    widths = np.repeat(rng.uniform(0.03, 0.08, size=(count, 1)), 3, axis=1)  # [m]
    weights = rng.uniform(-0.12, 0.12, size=count)  # [m]
    network = MRAN.from_units(centres, widths, weights, **preset_parameters(service.settings.mran_preset))
    state = network.to_state()
    key = (service.control.operator, service.control.tool)
    service.repository.replace_memory(
        *key, state=state, units=network.n_units, parameters=state["params"], preset="bench"
    )
    service.control.ask(ReloadMemory(*key), timeout=10.0)


def _thread_cpu_seconds(native_id: int | None) -> float:
    """utime + stime of one thread of this process [s] (0 if unknown)."""
    if native_id is None:
        return 0.0
    try:
        fields = Path(f"/proc/self/task/{native_id}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _viser_thread_id(scene: CellScene) -> int | None:
    """OS id of the thread that runs viser's event loop (None if it does not answer)."""
    if scene.server is None:
        return None

    async def native_id() -> int:
        return threading.get_native_id()

    try:
        return asyncio.run_coroutine_threadsafe(native_id(), scene.server.get_event_loop()).result(5.0)
    except Exception:
        return None


class _Operator:
    """Scripted joystick: a circle with the deadman held, zoom corrections every 3 s."""

    def __init__(self, service: Service) -> None:
        self.control = service.control
        self.seq = 0
        self.halts = 0
        self.start = time.monotonic()

    def send(self, deadman: bool = True) -> None:
        elapsed = time.monotonic() - self.start
        phase = 2.0 * math.pi * elapsed / 8.0
        zoom = (0.0, 0.8, 0.0, -0.8)[int(elapsed / 3.0) % 4]
        joystick = JoystickInput(x=0.3 * math.cos(phase), y=0.3 * math.sin(phase), zoom=zoom, deadman=deadman)
        self.seq += 1
        self.control.send(SubmitInput(InputSample(self.seq, joystick, time.monotonic())))

    def arm(self) -> None:
        """Release the deadman, then hold it: the loop re-arms after any halt this way."""
        self.send(deadman=False)
        time.sleep(3 * INPUT_PERIOD_S)
        self.send()

    def run_for(self, seconds: float) -> None:
        """Stream input for ``seconds``; re-arm after a halt (a late input on a busy
        machine halts the loop, as it must), counting the halts."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            state = self.control.state()
            if state is not None and state.snapshot.decision.mode == "halted":
                self.halts += 1
                self.arm()
            else:
                self.send()
            time.sleep(INPUT_PERIOD_S)


def measure(seconds: float, rate: float, units: int, browser: bool) -> dict[str, float]:
    """Run the service, the scene and (optionally) one browser; return the figures."""
    with tempfile.TemporaryDirectory() as folder:
        # A given admin password: no first-start login link printed into the figures.
        settings = Settings(data_dir=Path(folder) / "data", admin_password="scene-bench-only")
        service = Service.build(settings)
        service.start()
        scene = CellScene(service, rate_hz=rate)
        try:
            teach_units(service, units)
            scene.start()
            operator = _Operator(service)
            service.control.send(SetControllerConnected(True))
            if browser:
                from playwright.sync_api import sync_playwright

                with sync_playwright() as playwright, tempfile.TemporaryDirectory() as profile:
                    context = playwright.chromium.launch_persistent_context(
                        profile,
                        executable_path=str(CHROMIUM),
                        args=CHROMIUM_ARGS,
                        headless=True,
                        viewport={"width": 1280, "height": 800},
                    )
                    # viser admits a websocket only with an admission (the relay's job in
                    # the service); the page opens one, its handshake carries the key.
                    viewer = SceneViewer("bench", admin=True, view="cell")
                    context.set_extra_http_headers({ADMISSION_HEADER: scene.admit(viewer)})
                    page = context.new_page()
                    page.goto(f"http://127.0.0.1:{scene.port}/")
                    page.get_by_text("Connected").first.wait_for(timeout=30_000)
                    figures = _measured(scene, operator, seconds)
                    figures["clients"] = len(scene.server.get_clients()) if scene.server else 0
                    context.close()
            else:
                figures = _measured(scene, operator, seconds)
                figures["clients"] = 0
            figures["units"] = scene.field.total_units
            figures["field_redraws"] = scene.field.redraws
        finally:
            service.control.send(SetControllerConnected(False))
            scene.stop()
            service.stop()
    return figures


def _mode(state: CoreState | None) -> str:
    """The loop's mode in ``state`` ("unknown" before the first state)."""
    return "unknown" if state is None else state.snapshot.decision.mode


def _measured(scene: CellScene, operator: _Operator, seconds: float) -> dict[str, Any]:
    operator.arm()  # input stopped while the page loaded: the loop halted
    operator.run_for(2.0)  # warm up: robots moving, the page has its first messages
    viser_id = _viser_thread_id(scene)
    viser_before, redraws_before = _thread_cpu_seconds(viser_id), scene.field.redraws
    robot_before = scene.fr.updates + scene.gr.updates
    control = scene.service.control
    before = control.ask(ReadTiming())
    scene.reset_stats()
    time.sleep(2.0 / scene.rate_hz)  # the reset takes effect at the thread's next step
    halts_before = operator.halts
    operator.run_for(seconds)
    stats = scene.stats()
    viser_cpu = _thread_cpu_seconds(viser_id) - viser_before
    after = control.ask(ReadTiming())
    return {
        "rate_hz": stats.rate_hz,
        "cpu_share": stats.cpu_share,
        "ms_per_update": 1000.0 * stats.cpu_seconds / max(stats.steps, 1),
        "viser_cpu_share": viser_cpu / stats.wall_seconds if viser_id else float("nan"),
        "robot_redraws": scene.fr.updates + scene.gr.updates - robot_before,
        "field_redraws_measured": scene.field.redraws - redraws_before,
        "errors": stats.errors,
        "mode": _mode(control.state()),
        "halts": operator.halts - halts_before,
        "loop_late_ratio": (after.late_ticks - before.late_ticks) / max(after.ticks - before.ticks, 1),
    }


def run(args: argparse.Namespace) -> int:
    """Measure; print a table, or ``{"rate_hz", "cpu_share"}`` with ``--json``."""
    browser = not args.no_browser
    if browser and not Path(CHROMIUM).exists():
        print(
            f"learning-camera bench scene: {CHROMIUM} not found (apt-get install chromium), "
            "or run with --no-browser"
        )
        return 2
    with contextlib.redirect_stdout(sys.stderr):  # viser prints its URL and "stopped"
        figures = measure(args.seconds, args.rate, args.units, browser)
    if args.json:
        print(
            json.dumps({"rate_hz": round(figures["rate_hz"], 2), "cpu_share": round(figures["cpu_share"], 4)})
        )
        return 0
    from rich.console import Console
    from rich.table import Table

    table = Table(
        title=f"3D scene at {args.rate:g} Hz, {figures['units']} units, "
        f"{figures['clients']} browser(s), {args.seconds:g} s"
    )
    table.add_column("figure")
    table.add_column("value", justify="right")
    verdict = "ok" if figures["cpu_share"] <= TARGET_SHARE else "over target"
    rows = [
        ("achieved update rate [Hz]", f"{figures['rate_hz']:.1f}"),
        (
            "scene thread CPU [share of one core]",
            f"{figures['cpu_share']:.3f} ({verdict}, target ≤ {TARGET_SHARE:.2f})",
        ),
        ("scene thread CPU per update [ms]", f"{figures['ms_per_update']:.2f}"),
        ("viser event-loop thread CPU [share]", f"{figures['viser_cpu_share']:.3f}"),
        ("robot redraws (FR + GR)", str(figures["robot_redraws"])),
        ("field redraws while measured", str(figures["field_redraws_measured"])),
        ("control loop late ticks meanwhile", f"{100.0 * figures['loop_late_ratio']:.2f}%"),
        ("loop halts re-armed by the script", str(figures["halts"])),
        ("loop mode at the end", str(figures["mode"])),
        ("update errors", str(figures["errors"])),
    ]
    for name, value in rows:
        table.add_row(name, value)
    Console().print(table)
    return 0
