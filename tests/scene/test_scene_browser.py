"""The scene through the relay in headless Chromium: it connects, draws, shows no console
error, and the camera view looks through the FR camera."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from support.polling import wait_until
from support.scene_helpers import CANVAS_OPAQUE, CHROMIUM_ARGS, RelayServer
from support.stored_memory import live_key, store_memory

from app.learning.mran import MRAN
from app.scene import CellScene
from app.service import Service

pytestmark = [pytest.mark.browser, pytest.mark.slow]
# Chromium's own notices in a headless, GPU-less run, not faults of the page.
BENIGN_CONSOLE = ("GPU stall due to ReadPixels", "WebGL is running in software mode")


@pytest.fixture(scope="module")
def taught(service: Service) -> None:
    """200 units for the live operator and tool, so the page has a field to draw."""
    rng = np.random.default_rng(6)
    centres = service.cell.description.sample_work_points(200, rng)
    network = MRAN.from_units(centres, np.full((200, 3), 0.05), rng.uniform(-0.1, 0.1, 200))
    store_memory(service, live_key(service), network)


@pytest.fixture
def browser_context(chromium: Path) -> Iterator:
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright, tempfile.TemporaryDirectory() as profile:
        context = playwright.chromium.launch_persistent_context(
            profile,
            executable_path=str(chromium),
            args=CHROMIUM_ARGS,
            headless=True,
            viewport={"width": 960, "height": 600},  # SwiftShader draws on the CPU
        )
        yield context
        context.close()


@pytest.fixture
def screenshot_dir(tmp_path: Path) -> Path:
    folder = Path(os.environ.get("SCENE_SCREENSHOT_DIR", tmp_path))
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def _open(context, url: str) -> tuple[object, list[str]]:
    page = context.new_page()
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda error: errors.append(str(error)))
    page.goto(url)
    if not url.rstrip("/").endswith("/camera"):  # the camera view shows no viser panel
        page.get_by_text("Connected").first.wait_for(timeout=30_000)
    page.locator("canvas").first.wait_for(timeout=30_000)
    page.wait_for_function(CANVAS_OPAQUE, timeout=60_000)
    return page, errors


def test_scene_connects_through_the_relay_without_console_errors(
    relay: RelayServer, scene: CellScene, taught: None, browser_context, screenshot_dir: Path
) -> None:
    page, errors = _open(browser_context, relay.http + "/scene/")
    wait_until(lambda: len(scene.server.get_clients()) >= 1, timeout=30)
    wait_until(lambda: scene.field.total_units == 200)
    page.screenshot(path=str(screenshot_dir / "scene-overview.png"))
    assert page.get_by_text("Learned zoom field").count() >= 1
    assert [e for e in errors if not any(b in e for b in BENIGN_CONSOLE)] == []


def test_camera_view_follows_the_fr_camera(
    relay: RelayServer, scene: CellScene, browser_context, screenshot_dir: Path
) -> None:
    before = set(scene.server.get_clients())
    page, errors = _open(browser_context, relay.http + "/scene/camera/")
    wait_until(lambda: set(scene.server.get_clients()) - before, timeout=30)
    (client_id,) = set(scene.server.get_clients()) - before
    wait_until(lambda: client_id in scene.followers.following())
    assert scene.field.visible_in(client_id) is None  # a clean camera image: no field
    assert client_id not in scene.controls  # and no GUI of its own
    assert not page.get_by_text("Show field of").first.is_visible()
    client = scene.server.get_clients()[client_id]
    camera = scene.camera.world_from_camera
    wait_until(lambda: np.allclose(client.camera.position, camera[:3, 3], atol=1e-3), timeout=20)
    looking = client.camera.look_at - client.camera.position
    np.testing.assert_allclose(looking / np.linalg.norm(looking), camera[:3, 2], atol=1e-3)
    page.wait_for_timeout(1000)  # a few frames at the followed pose
    page.screenshot(path=str(screenshot_dir / "scene-camera.png"))

    assert [e for e in errors if not any(b in e for b in BENIGN_CONSOLE)] == []


def test_the_overview_can_look_through_the_camera_and_back(
    relay: RelayServer, scene: CellScene, browser_context
) -> None:
    before = set(scene.server.get_clients())
    page, errors = _open(browser_context, relay.http + "/scene/")
    wait_until(lambda: set(scene.server.get_clients()) - before, timeout=30)
    (client_id,) = set(scene.server.get_clients()) - before
    wait_until(lambda: scene.field.visible_in(client_id) == (True, True))
    page.get_by_label("Look through camera").dispatch_event("click")  # the per-client toggle
    wait_until(lambda: client_id in scene.followers.following())
    wait_until(lambda: scene.field.visible_in(client_id) == (False, False))  # no overlay
    page.get_by_label("Look through camera").dispatch_event("click")
    wait_until(lambda: client_id not in scene.followers.following())
    wait_until(lambda: scene.field.visible_in(client_id) == (True, True))
    assert [e for e in errors if not any(b in e for b in BENIGN_CONSOLE)] == []


#: The console's cell frame in a 1280 × 800 window (static/console.css: the side column is
#: 500 px wide, the two views share 85 % of the height).
CONSOLE_FRAME = {"width": 750, "height": 330}
#: Every element of the panel's "Learned field" folder that sticks out of the box that clips
#: it (the nearest ancestor that does not let its content overflow): text the panel cuts off.
CUT_OFF_JS = """() => {
  const title = [...document.querySelectorAll('b, strong')].find(b => b.textContent === 'Learned zoom field');
  if (!title) return null;
  let clip = title.parentElement;
  while (clip && getComputedStyle(clip).overflowX === 'visible') clip = clip.parentElement;
  const edge = clip.getBoundingClientRect();
  let folder = title;
  while (folder.parentElement && !folder.parentElement.textContent.includes('learned zoom offset'))
    folder = folder.parentElement;
  return [...folder.parentElement.querySelectorAll('*')]
    .filter(e => { const r = e.getBoundingClientRect();
                   return r.width > 0 && (r.right > edge.right + 0.5 || r.left < edge.left - 0.5
                                          || r.bottom > Math.min(edge.bottom, innerHeight) + 0.5); })
    .map(e => e.textContent.slice(0, 60));
}"""

#: The box of viser's control panel: the outermost element that holds both the "Connected"
#: status and the "Learned field" folder (and is no wider than the page).
PANEL_BOX_JS = """() => {
  const status = [...document.querySelectorAll('*')].find(e => e.textContent === 'Connected');
  let box = status;
  while (box.parentElement && !box.parentElement.textContent.includes('Look through camera'))
    box = box.parentElement;
  const r = box.parentElement.getBoundingClientRect();
  return {width: r.width, bottom: r.bottom};
}"""


def test_the_field_panel_text_fits_the_panel(
    relay: RelayServer, service: Service, scene: CellScene, browser_context
) -> None:
    key = (live_key(service)[0], "inspection_probe")  # the longest tool name
    store_memory(
        service, key, MRAN.from_units(np.array([[1.2, -0.95, 0.9]]), np.full((1, 3), 0.08), np.array([-0.4]))
    )
    before = set(scene.server.get_clients())
    page, _ = _open(browser_context, relay.http + "/scene/")
    page.set_viewport_size(CONSOLE_FRAME)
    wait_until(lambda: set(scene.server.get_clients()) - before, timeout=30)
    (client_id,) = set(scene.server.get_clients()) - before
    wait_until(lambda: client_id in scene.controls, timeout=20)
    scene.controls[client_id].tool.value = "inspection_probe"
    wait_until(
        lambda: (
            scene.field.picture_of(client_id) is not None and scene.field.picture_of(client_id).key == key
        ),
        timeout=20,
    )
    page.get_by_text("inspection_probe").first.wait_for(timeout=20_000)
    assert page.evaluate(CUT_OFF_JS) == []
    # The whole panel (small, its choices folded) leaves most of the cell in view, and ends
    # in it (viser's medium width, 320 px, took 43 % of this frame).
    panel = page.evaluate(PANEL_BOX_JS)
    assert panel["width"] <= 0.35 * CONSOLE_FRAME["width"], panel
    assert panel["bottom"] <= CONSOLE_FRAME["height"], panel
