"""The default console (3D views on) in headless, software-rendered Chromium, driven with an
emulated gamepad for a while as an operator drives it, while the service measures the input
age: the drive of ``bench console`` and of the browser test that checks what it does.

What is measured, and where:

- the input age and the mode as the *service* reports them: an observer's websocket
  (``/ws``) receives the state 50 times a second, each with ``input_age_ms`` (the age of
  the latest input by the server's clock when the state was made) and the halt reason;
- the views' frame rates inside each iframe: ``static/scene-frame.js`` counts the
  animation-frame turns in which the view issued WebGL draw calls
  (``window.lcpSceneFrames()``), read at the start and at the end of the drive;
- the CPU each process took during the drive (``cpu_share``: CPU seconds per second of
  driving, from ``/proc``, for Chromium's GPU process, each renderer, the server and its
  children, and the rest), and ``uptime``'s load, as the machine's load shifts the rest.
"""

from __future__ import annotations

import itertools
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from app.bench.console_client import ConsoleClient
from app.bench.console_page import open_console, read_state, set_pad, wait_for, wait_for_views
from app.bench.server_process import ServerProcess

#: The targets of a drivable console on this kind of machine (reported, not asserted).
MAX_INPUT_AGE_P99_MS = 50.0
MIN_VIEW_FPS = 10.0
SETTLE_MS = 5000  # [ms] after both views drew their first frame, before the deadman


@dataclass
class Drive:
    """What one drive saw: the figures, and the states it drove through."""

    figures: dict[str, Any]
    states: list[dict]  # the observer's, at LCP_OBSERVER_STATE_RATE_HZ (10 per second)
    start: dict  # the service's state when the deadman was pressed
    end: dict  # and when the drive ended
    fps: list[float]  # the cell's and the camera view's frames per second
    problems: list[str]  # the page's console errors

    def missed_targets(self) -> list[str]:
        """The targets of a drivable console this drive missed."""
        halts = self.figures["halts"]
        checks = (
            ("no stale-input halt", not [r for r in halts if r and "input older than" in r]),
            ("running all along", halts == {}),
            (
                f"input age p99 <= {MAX_INPUT_AGE_P99_MS:g} ms",
                self.figures["input_age_p99_ms"] <= MAX_INPUT_AGE_P99_MS,
            ),
            (f"views >= {MIN_VIEW_FPS:g} fps", min(self.fps) >= MIN_VIEW_FPS),
        )
        return [name for name, met in checks if not met]


def drive_console(
    browser: Any, server: ServerProcess, seconds: float, screenshots: Path | None = None
) -> Drive:
    """Log in through the default page, press LB once both views draw, and drive for
    ``seconds`` [s]: back and forth along y (2 s each way) and up and down, the zoom pulled
    closer for the first 10 s, so that the GR moves all along and the memory learns. After
    a halt the pad's LB is released and pressed again, as an operator would, so that the
    figures cover the whole drive. ``screenshots``: where to save the page and the camera
    pane while still driving (after the measurement: a screenshot stalls the page)."""
    token = server.login()  # both logins (an argon2 hash each) before the page opens
    read_state(server)
    context, page, problems = open_console(browser, server)  # the page takes control
    observer = ConsoleClient(server.ws, token=token, stream=False)  # then an observer
    try:
        cell, camera = wait_for_views(page)
        page.wait_for_timeout(SETTLE_MS)  # the views' first seconds: scene, shaders, field
        set_pad(page)
        wait_for(
            lambda: read_state(server)["halt_reason"] == "deadman released",
            what="the pad's input at the service",
        )
        set_pad(page, buttons=[4])  # LB: the deadman
        wait_for(lambda: read_state(server)["mode"] == "running", what="running after LB")
        start = read_state(server)
        observer.states.clear()
        frames_before = [frame.evaluate("window.lcpSceneFrames()") for frame in (cell, camera)]
        cpu_before = _cpu_seconds(server.process.pid)
        began = time.monotonic()
        while (elapsed := time.monotonic() - began) < seconds:
            y = -0.6 if int(elapsed / 2.0) % 2 == 0 else 0.6
            z = 0.4 if int(elapsed / 3.0) % 2 == 0 else -0.4
            zoom = -1.0 if elapsed < 10.0 else 0.0
            if observer.states and observer.states[-1]["mode"] != "running":
                set_pad(page, axes=(y, 0, zoom, -z))  # after a halt: release, then press again
                time.sleep(0.1)
            set_pad(page, axes=(y, 0, zoom, -z), buttons=[4])
            time.sleep(0.25)
        drove_s = time.monotonic() - began
        cpu_after = _cpu_seconds(server.process.pid)
        frames_after = [frame.evaluate("window.lcpSceneFrames()") for frame in (cell, camera)]
        states = list(observer.states)
        end = read_state(server)
        if screenshots is not None:
            screenshots.mkdir(parents=True, exist_ok=True)
            page.screenshot(path=str(screenshots / "console-overview.png"))
            page.locator("#camera-frame").screenshot(path=str(screenshots / "console-camera-view.png"))
        set_pad(page)  # deadman released
    finally:
        observer.close()
        context.close()
    fps = [(after - before) / drove_s for before, after in zip(frames_before, frames_after, strict=True)]
    return Drive(
        _figures(states, start, end, fps, drove_s, cpu_before, cpu_after), states, start, end, fps, problems
    )


def _figures(
    states: list[dict],
    start: dict,
    end: dict,
    fps: list[float],
    drove_s: float,
    cpu_before: dict[str, float],
    cpu_after: dict[str, float],
) -> dict[str, Any]:
    first_halt = next((i for i, s in enumerate(states) if s["mode"] != "running"), None)
    ages = [s["input_age_ms"] for s in states if s["input_age_ms"] is not None]
    halts: dict[str, int] = {}
    for s in states:
        if s["mode"] != "running":
            halts[s["halt_reason"]] = halts.get(s["halt_reason"], 0) + 1
    travelled = sum(
        math.dist(a["gr"]["tool_position"], b["gr"]["tool_position"]) for a, b in itertools.pairwise(states)
    )
    return {
        "drive_s": round(drove_s, 1),
        "states": len(states),
        "input_age_p50_ms": round(_percentile(ages, 0.5), 1),
        "input_age_p99_ms": round(_percentile(ages, 0.99), 1),
        "input_age_max_ms": round(max(ages), 1),
        "halts": halts,
        "first_halt_at_s": None if first_halt is None else first_halt / 50,
        "cell_view_fps": round(fps[0], 1),
        "camera_view_fps": round(fps[1], 1),
        "gr_travelled_m": round(travelled, 3),
        "gr_end_to_end_m": round(math.dist(start["gr"]["tool_position"], end["gr"]["tool_position"]), 3),
        "learned_offset_min_m": min(s["zoom"]["learned_offset"] for s in states),
        "learned_offset_m": end["zoom"]["learned_offset"],
        "units": end["memory"]["units"],
        "load_average": os.getloadavg(),
        "cpu_share": {
            role: round((cpu_after[role] - cpu_before.get(role, 0.0)) / drove_s, 2)
            for role in sorted(cpu_after)
        },
    }


def _descendants(root: int) -> list[int]:
    """The process ids under ``root`` (its children, theirs, ...), from /proc."""
    children: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        children.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    found, todo = [], [root]
    while todo:
        for child in children.get(todo.pop(), []):
            found.append(child)
            todo.append(child)
    return found


def _has_worker(pid: int) -> bool:
    """Whether the process runs a dedicated worker thread: viser's page talks to its
    websocket from one, so this is the renderer of the 3D views (the console has none)."""
    for comm in Path(f"/proc/{pid}/task").glob("*/comm"):
        try:
            if comm.read_text().startswith("DedicatedWorker"):
                return True
        except OSError:
            continue
    return False


def _cpu_seconds(server_pid: int) -> dict[str, float]:
    """CPU seconds (user + system) so far of this test's processes, by role: Chromium's
    ``gpu``, the ``views renderer`` and each other ``renderer <pid>`` (the console's, a
    spare), the ``server`` and its ``server children`` (the
    control process), ``other`` (Chromium's browser and utility processes, Playwright's
    driver), and ``pytest`` / this process (the observer's websocket)."""
    tick = os.sysconf("SC_CLK_TCK")
    server_tree = {server_pid, *_descendants(server_pid)}
    seconds: dict[str, float] = {}
    for pid in [os.getpid(), *_descendants(os.getpid())]:
        try:
            fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
            command = Path(f"/proc/{pid}/cmdline").read_bytes()  # Chromium's: one string
        except OSError:
            continue
        if pid == os.getpid():
            role = "pytest"
        elif pid == server_pid:
            role = "server"
        elif pid in server_tree:
            role = "server children"
        elif b"--type=gpu-process" in command:
            role = "gpu"
        elif b"--type=renderer" in command and b"--top-chrome-webui" not in command:
            role = "views renderer" if _has_worker(pid) else f"renderer {pid}"
        else:
            role = "other"
        seconds[role] = seconds.get(role, 0.0) + (int(fields[11]) + int(fields[12])) / tick
    return seconds


def _percentile(values: list[float], share: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, math.ceil(share * len(ordered)) - 1)]
