"""``learning-camera bench video``: the camera's video in the default console, glass to glass.

A real ``serve`` with a 640×480 @ 30 fps lavfi source that shows each frame's number in
bars (:mod:`app.bench.video_measure`), the console logged in in headless Chromium with its
3D cell view on, and every displayed frame read back from its pixels: latency from the
service's release of the frame to its display, and the frames displayed per second
(needs Debian's Chromium and Playwright)."""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

from app.bench.console_page import CHROMIUM, CHROMIUM_ARGS, open_console, session_token
from app.bench.mjpeg_camera import MjpegCamera
from app.bench.server_process import start_server
from app.bench.video_measure import numbered_source

TARGETS = {"latency_p50_ms": 100.0, "latency_p99_ms": 200.0, "fps_displayed": 25.0}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``bench video``."""
    parser.add_argument("--seconds", type=float, default=20.0, help="how long to watch [s]")
    parser.add_argument("--width", type=int, default=640, help="the source's width [px]")
    parser.add_argument("--height", type=int, default=480, help="the source's height [px]")
    parser.add_argument("--fps", type=int, default=30, help="the source's frame rate [1/s]")
    parser.add_argument("--no-views", action="store_true", help="with the 3D views off")
    parser.add_argument("--codec", choices=("vp8", "h264"), default="vp8", help="LCP_VIDEO_CODEC")
    parser.add_argument(
        "--source",
        choices=("lavfi", "mjpeg"),
        default="lavfi",
        help="a lavfi graph, or an IP camera's MJPEG over HTTP on loopback (app/bench/mjpeg_camera.py)",
    )


def wait_for_video(page, timeout_s: float = 30.0) -> None:
    """The console's ``#camera-video`` shown and playing."""
    page.locator("#camera-video").wait_for(state="visible", timeout=timeout_s * 1000)
    page.wait_for_function(
        "() => { const v = document.getElementById('camera-video');"
        " return v.readyState >= 2 && v.currentTime > 0 && v.videoWidth > 0; }",
        timeout=timeout_s * 1000,
    )


def measure(server, seconds: float, views: bool = True, released_ms=None) -> dict:
    """Watch the console's video for ``seconds`` on ``server`` (serving a numbered source;
    ``released_ms``: when each frame number left the source, see ``video_measure.collect``)."""
    from playwright.sync_api import sync_playwright

    from app.bench.video_measure import collect, start_watching, video_status

    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            context, page, problems = open_console(browser, server, views=False)
            if views:
                cell = page.frame_locator("#scene-frame")
                cell.locator("canvas").first.wait_for(timeout=60000)
            else:
                page.locator("#show-3d").uncheck()
            wait_for_video(page)
            time.sleep(1.0)  # past the first frames' start-up
            start_watching(page)
            time.sleep(seconds)
            figures = collect(page, video_status(server.http, session_token(server)), released_ms)
            shown = page.locator("#st-video").inner_text()
            context.close()
        finally:
            browser.close()
    return {
        **figures.as_json(),
        "views": views,
        "status_bar": shown,
        "console_errors": problems,
        "load_average": [round(v, 2) for v in os.getloadavg()],
        "cpus": os.cpu_count(),
    }


def run(args: argparse.Namespace) -> int:
    """Serve a numbered source, watch it in the console; print the figures (JSON with --json)."""
    if not Path(CHROMIUM).exists():
        print(f"learning-camera bench video: {CHROMIUM} not found (apt-get install chromium)")
        return 2
    camera = MjpegCamera(args.width, args.height, args.fps) if args.source == "mjpeg" else None
    source = camera.url if camera is not None else numbered_source(args.width, args.height, args.fps)
    try:
        with tempfile.TemporaryDirectory() as folder:
            server = start_server(
                Path(folder) / "data",
                timeout=120.0,
                LCP_CAMERA_SOURCE=source,
                LCP_CAMERA_FPS=str(args.fps),
                LCP_VIDEO_CODEC=args.codec,
            )
            try:
                released = camera.sent_at_ms if camera is not None else None
                figures = measure(server, args.seconds, views=not args.no_views, released_ms=released)
            finally:
                server.stop()
    finally:
        if camera is not None:
            camera.close()
    figures["source"] = args.source
    figures["codec"] = args.codec
    figures["missed_targets"] = [
        name
        for name, target in TARGETS.items()
        if (figures[name] < target if name == "fps_displayed" else figures[name] > target)
    ]
    if args.json:
        print(json.dumps(figures))
        return 0
    print(
        f"video ({figures['source']}, {figures['codec']}) {figures['width']}x{figures['height']} @ "
        f"{figures['fps_source']:g} fps: displayed "
        f"{figures['fps_displayed']:.1f} fps, latency p50 {figures['latency_p50_ms']:.0f} ms, p99 "
        f"{figures['latency_p99_ms']:.0f} ms over {figures['frames']} frames (3D views "
        f"{'on' if figures['views'] else 'off'}; load {figures['load_average']})"
    )
    print("targets missed: " + (", ".join(figures["missed_targets"]) or "none"))
    return 0
