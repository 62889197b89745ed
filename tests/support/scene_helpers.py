"""Helpers of the scene tests: a relay served by uvicorn, a client of viser's websocket."""

from __future__ import annotations

import contextlib
import socket
import threading

import msgspec
import uvicorn
import viser
from fastapi import FastAPI
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from app.bench.console_page import CHROMIUM_ARGS
from app.scene import CellScene
from app.scene.scene_admissions import ADMISSION_HEADER
from app.scene.scene_viewer import SceneViewer
from support.polling import wait_until


class RelayServer:
    """uvicorn serving a small app with the relay router, in a thread, on loopback."""

    def __init__(self, app: FastAPI) -> None:
        with socket.socket() as probe:
            probe.bind(("127.0.0.1", 0))
            self.port = probe.getsockname()[1]
        config = uvicorn.Config(
            app, host="127.0.0.1", port=self.port, log_level="warning", ws_max_size=65536
        )  # the service's default 16 × 4096 bytes
        self.server = uvicorn.Server(config)
        self.thread = threading.Thread(target=self.server.run, daemon=True)
        self.thread.start()
        wait_until(lambda: self.server.started)
        self.http = f"http://127.0.0.1:{self.port}"
        self.ws = f"ws://127.0.0.1:{self.port}"

    def stop(self) -> None:
        self.server.should_exit = True
        self.thread.join(timeout=10)


VISER_SUBPROTOCOL = f"viser-v{viser.__version__}"


def client_message(kind: str, **fields: object) -> bytes:
    """A message as viser's browser client sends it: msgpack of its fields and type."""
    return msgspec.msgpack.encode({"type": kind, **fields})


CAMERA = client_message(
    "ViewerCameraMessage",
    wxyz=(1.0, 0.0, 0.0, 0.0),
    position=(3.0, 3.0, 3.0),
    fov=1.0,
    near=0.01,
    far=100.0,
    image_height=480,
    image_width=640,
    look_at=(0.0, 0.0, 0.0),
    up_direction=(0.0, 0.0, 1.0),
)


class ViserTestClient:
    """A websocket straight to viser's port (or the relay), speaking as viser's browser
    client does: it reports a camera (viser counts a client connected after its first
    camera message) and reads whatever comes back in a thread."""

    def __init__(self, url: str, headers: dict[str, str] | None = None) -> None:
        self.ws = connect(
            url,
            subprotocols=[VISER_SUBPROTOCOL],
            additional_headers=headers or {},
            open_timeout=10,
            max_size=2**26,
        )
        self.received = 0  # messages from viser
        self.closed: tuple[int | None, str | None] | None = None
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()
        self.send(CAMERA)

    def send(self, data: bytes) -> None:
        """Send one frame (errors once closed are ignored: the close is what tests read)."""
        with contextlib.suppress(ConnectionClosed):
            self.ws.send(data)

    def _read(self) -> None:
        try:
            for _ in self.ws:
                self.received += 1
        except ConnectionClosed:
            pass
        self.closed = (self.ws.close_code, self.ws.close_reason)

    def close(self) -> None:
        """Close the websocket."""
        self.ws.close()
        self._thread.join(timeout=5)


def admitted_client(scene: CellScene, viewer: SceneViewer) -> tuple[ViserTestClient, int]:
    """A client let in by an admission as ``viewer``, and its id once the scene has it."""
    before = set(scene.server.get_clients())
    client = ViserTestClient(f"ws://127.0.0.1:{scene.port}/", {ADMISSION_HEADER: scene.admit(viewer)})
    wait_until(lambda: set(scene.server.get_clients()) - before, timeout=10)
    (client_id,) = set(scene.server.get_clients()) - before
    if viewer.view == "cell":
        wait_until(lambda: client_id in scene.controls)
    return client, client_id


# -- in a browser ------------------------------------------------------------------------------
#: viser keeps the canvas translucent until its environment map has faded in.
CANVAS_OPAQUE = "() => [...document.querySelectorAll('canvas')].some(c => c.style.opacity === '1')"


@contextlib.contextmanager
def scene_in_browser(
    relay_http: str,
    scene: CellScene,
    chromium: str,
    position: tuple[float, float, float],
    look_at: tuple[float, float, float],
):
    """Headless Chromium showing the relayed scene, its viewport at ``position`` looking at
    ``look_at`` [m, world]; yields ``(page, client_id)`` once the canvas is drawn."""
    import tempfile

    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright, tempfile.TemporaryDirectory() as profile:
        context = playwright.chromium.launch_persistent_context(
            profile,
            executable_path=str(chromium),
            args=CHROMIUM_ARGS,
            headless=True,
            viewport={"width": 1280, "height": 720},
        )
        try:
            before = set(scene.server.get_clients())
            page = context.new_page()
            page.goto(relay_http + "/scene/")
            page.get_by_text("Connected").first.wait_for(timeout=30_000)
            page.wait_for_function(CANVAS_OPAQUE, timeout=60_000)
            wait_until(lambda: set(scene.server.get_clients()) - before, timeout=30)
            (client_id,) = set(scene.server.get_clients()) - before
            client = scene.server.get_clients()[client_id]
            client.camera.position, client.camera.look_at = position, look_at
            yield page, client_id
        finally:
            context.close()
