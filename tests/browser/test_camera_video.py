"""The camera's live video in the default console page, in headless Chromium against a real
server: shown in #camera-video with the 3D cell view on, every displayed frame read back
from its pixels; the rendered view one click away; an MJPEG camera that goes away for 3 s
is shown lost and comes back without a reload. (The latency and frame-rate targets are
``bench video``'s: nothing here asserts a speed.)"""

from __future__ import annotations

import time
from collections.abc import Iterator

import pytest
from support.console_page import keep_driving, open_console, read_state, set_pad, wait_for
from support.mjpeg_camera import MjpegCamera
from support.served_app import ServerProcess, start_server

from app.bench.console_page import session_token
from app.bench.video_bench import wait_for_video
from app.bench.video_measure import NUMBERED_SOURCE, collect, start_watching, video_status

# True once ``count`` more frames were displayed, false after 5 s without them.
NEXT_FRAMES = """
(count) => new Promise((resolve) => {
  const video = document.getElementById("camera-video");
  let seen = 0;
  const timer = setTimeout(() => resolve(false), 5000);
  const onFrame = () => {
    seen += 1;
    if (seen >= count) { clearTimeout(timer); resolve(true); } else video.requestVideoFrameCallback(onFrame);
  };
  video.requestVideoFrameCallback(onFrame);
})
"""

pytestmark = pytest.mark.slow  # a real server and Chromium, for seconds


@pytest.fixture(scope="module")
def camera_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServerProcess]:
    server = start_server(tmp_path_factory.mktemp("camera") / "data", LCP_CAMERA_SOURCE=NUMBERED_SOURCE)
    yield server
    server.stop()


def _cell_view_drawing(page) -> None:
    page.frame_locator("#scene-frame").locator("canvas").first.wait_for(timeout=60000)


def test_the_default_page_shows_the_live_video_frame_after_frame(browser, camera_server) -> None:
    context, page, problems = open_console(browser, camera_server, views=False)
    try:
        _cell_view_drawing(page)  # the 3D cell view is on, as by default
        wait_for_video(page)
        assert page.locator("#camera-frame").is_hidden()
        start_watching(page)
        time.sleep(3.0)
        shown = page.evaluate("window.__frames")
        figures = collect(page, video_status(camera_server.http, session_token(camera_server)))
        numbers = [number for number, _, _ in shown]
        assert len(numbers) >= 20 and numbers == sorted(numbers)  # frames in their order
        assert numbers[-1] - numbers[0] >= 20  # and new ones: the picture moves
        assert (figures.width, figures.height) == (640, 480)
        # Displayed after the service released it: a frame number read wrong would break this.
        assert figures.latency_p50_ms > 0
        assert page.locator("#st-video").inner_text().endswith("fps")
        assert page.locator("#camera-notice").is_hidden()
        assert problems == []
    finally:
        context.close()


def test_the_rendered_view_is_one_click_away_and_remembered(browser, camera_server) -> None:
    context, page, problems = open_console(browser, camera_server, views=False)
    try:
        wait_for_video(page)
        toggle = page.locator("#camera-view-toggle")
        toggle.click()
        page.locator("#camera-frame").wait_for(state="visible")
        assert toggle.inner_text() == "Show camera video"
        # The video stays on screen as an inset (the robots move only while it shows).
        assert "inset" in page.locator("#camera-eyes").get_attribute("class")
        page.reload()
        page.locator("#st-connection", has_text="connected").wait_for(timeout=15000)
        page.locator("#camera-view-toggle", has_text="Show camera video").wait_for(timeout=10000)
        assert page.locator("#camera-frame").is_visible()  # the choice outlives the page
        page.locator("#camera-view-toggle").click()
        wait_for_video(page)
        assert page.locator("#camera-frame").is_hidden()
        assert "inset" not in (page.locator("#camera-eyes").get_attribute("class") or "")
        assert problems == []
    finally:
        context.close()


def test_an_mjpeg_camera_that_goes_away_halts_the_robots_and_comes_back_without_a_reload(
    browser, tmp_path
) -> None:
    camera = MjpegCamera()
    server = start_server(tmp_path / "data", LCP_CAMERA_SOURCE=camera.url)
    try:
        context, page, problems = open_console(browser, server, views=False)
        try:
            wait_for_video(page)
            said: list[str] = []
            page.on("console", lambda message: said.append(message.text))
            page.evaluate("window.__sameDocument = true")
            keep_driving(page, server, (0.3, 0, 0, 0), lambda s: s["mode"] == "running")
            camera.go_away(3.0)
            gone = time.monotonic()
            page.locator("#camera-notice").wait_for(state="visible", timeout=5000)
            noticed_s = time.monotonic() - gone
            assert "camera" in page.locator("#camera-notice").inner_text()
            assert page.locator("#st-video").inner_text() == "lost"
            # Driving on, the deadman held: the robots halt for want of the video.
            halted = wait_for(
                lambda: (
                    "camera video lost" in (read_state(server)["halt_reason"] or "") and read_state(server)
                ),
                timeout=5.0,
                what="the camera video lost halt",
            )
            assert halted["mode"] == "halted"
            page.locator("#camera-notice").wait_for(state="hidden", timeout=20000)
            # Frames again: the next ones are displayed (not one left on screen).
            assert page.evaluate(NEXT_FRAMES, 10), said
            # Held all along, the deadman must be released and pressed before motion resumes.
            time.sleep(0.3)
            still = read_state(server)
            assert still["mode"] == "halted" and "release and press" in still["halt_reason"], still
            set_pad(page, axes=(0.3, 0, 0, 0), buttons=[])
            wait_for(lambda: read_state(server)["halt_reason"] == "deadman released", what="LB released")
            keep_driving(page, server, (0.3, 0, 0, 0), lambda s: s["mode"] == "running")
            assert page.evaluate("window.__sameDocument") is True  # no reload
            assert noticed_s < 3.0  # seen while the camera was still away
            status = video_status(server.http, session_token(server))
            assert status["opens"] >= 2 and status["status"] == "live"
            assert problems == []
        finally:
            context.close()
    finally:
        server.stop()
        camera.close()


def test_a_stereo_camera_shows_its_left_eye_side_by_side_or_as_an_anaglyph(browser, tmp_path) -> None:
    server = start_server(
        tmp_path / "data",
        LCP_CAMERA_SOURCE="lavfi:testsrc2=size=320x240:rate=30",
        LCP_CAMERA_SOURCE_RIGHT="lavfi:testsrc2=size=160x120:rate=30",
    )
    try:
        context, page, problems = open_console(browser, server, views=False)
        try:
            wait_for_video(page)
            mode = page.locator("#stereo-mode")
            assert mode.is_visible() and mode.input_value() == "left"
            assert page.locator("#camera-video-right").is_hidden()
            mode.select_option("side-by-side")
            right = page.locator("#camera-video-right")
            right.wait_for(state="visible")
            page.wait_for_function("() => document.getElementById('camera-video-right').videoWidth === 160")
            assert page.evaluate("document.getElementById('camera-video').videoWidth") == 320
            mode.select_option("anaglyph")
            assert "eyes-anaglyph" in page.locator("#camera-eyes").get_attribute("class")
            blend = page.evaluate(
                "getComputedStyle(document.getElementById('camera-video-right')).mixBlendMode"
            )
            assert blend == "screen" and right.is_visible()
            assert problems == []
        finally:
            context.close()
    finally:
        server.stop()
