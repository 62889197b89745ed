"""The 3D scene of the cell in viser, updated from the control loop's snapshots.

:class:`CellScene` runs a :class:`viser.ViserServer` on loopback (the service relays its
page and websocket, :mod:`app.api.scene_relay`) and its own thread at 20-30 Hz. That
thread only *reads* the control port's state (an immutable object replaced every tick)
and the committed memories in the database (:class:`~app.scene.stored_memories.StoredMemories`):
it never calls into the control core. Per update it redraws the robots that moved, the camera's view cone and
zoom axis, the tool trail and the viewports that look through the camera; the learned
zoom field, the units and the learned viewpoint field are redrawn only when the committed
revision of the shown (operator, tool) changes, and at most every ``field_interval`` seconds while the
operator teaches.

Each browser has its own GUI and field (``client.gui``, ``client.scene``): the relay
tells the scene who the viewer is through a one-time admission
(:class:`~app.scene.scene_admissions.SceneAdmissions`), which is also the only way in:
a websocket to viser's port without one is closed before viser reads a message of it.
"""

from __future__ import annotations

import contextlib
import functools
import io
import logging
import queue
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
import viser

from app.learning import MRAN
from app.learning.preference_networks import PreferenceNetworks
from app.learning.presets import preset_parameters
from app.scene.camera_view import CameraView, look_through, release_view
from app.scene.colour_scale import colour_limit
from app.scene.field_layer import FieldLayer
from app.scene.field_region import FieldRegion
from app.scene.loopback_host import is_loopback
from app.scene.robot_views import RobotView, ToolBody
from app.scene.scene_admissions import ADMISSION_HEADER, SceneAdmissions
from app.scene.scene_controls import CameraFollowers, ClientControls
from app.scene.scene_thread import RateThread, ThreadStats
from app.scene.scene_viewer import SceneViewer
from app.scene.sight_blockers import SightBlockers
from app.scene.sight_line import SightLine
from app.scene.static_scene import add_static_scene, set_overview_camera
from app.scene.stored_memories import StoredMemories
from app.scene.tool_trail import ToolTrail
from app.scene.viewpoint_field import nominal_camera
from app.scene.viewpoint_layer import ViewpointLayer

if TYPE_CHECKING:
    from app.loop.control_loop import LoopSnapshot
    from app.runtime.control_port import CoreState
    from app.service import Service

log = logging.getLogger(__name__)
REFUSED_CLOSE_CODE = 1008  # a websocket that did not come through the relay


class SceneError(ValueError):
    """A scene that cannot be made as asked (e.g. a host that is not loopback)."""


def _require_loopback(host: str) -> None:
    if not is_loopback(host):
        raise SceneError(f"the scene listens on loopback only (127.0.0.1, ::1), got {host!r}")


def _zoom_network(networks: Callable[[], PreferenceNetworks]) -> MRAN:
    """The zoom network of the key's networks (read when the field needs them)."""
    return networks().zoom


class CellScene:
    """The viser scene of one service: robots, camera, learned fields, units and trail.

    Parameters:
        service: the running service; only ``loop.snapshot``, ``memory`` and ``cell``
            are read.
        host, port: where viser listens; loopback only. ``port=0`` (the default) lets the
            OS pick a free port; read :attr:`port` after :meth:`start`.
        rate_hz: update rate of the scene thread [Hz].
        field_interval: least time between two redraws of one browser's field [s].
    """

    def __init__(
        self,
        service: Service,
        *,
        host: str = "127.0.0.1",
        port: int = 0,
        rate_hz: float = 25.0,
        field_interval: float = 0.5,
    ) -> None:
        _require_loopback(host)
        if not 1.0 <= rate_hz <= 60.0:
            raise SceneError(f"rate_hz must be within [1, 60] Hz, got {rate_hz!r}")
        self.service = service
        self.host, self._port = host, port
        self.rate_hz = rate_hz
        self.field_interval = field_interval  # [s]
        self.server: viser.ViserServer | None = None
        self.admissions = SceneAdmissions()
        self.followers = CameraFollowers()
        self.controls: dict[int, ClientControls] = {}  # per overview client (scene thread)
        self.refused = 0  # websockets closed for coming without an admission
        self._thread = RateThread(self._step, rate_hz, name="cell-scene")
        self._viewers: dict[int, SceneViewer] = {}  # admitted, not yet connected to viser
        # Connects and disconnects arrive on viser's threads; the scene thread applies them.
        self._arrivals: queue.SimpleQueue[tuple[viser.ClientHandle, SceneViewer] | int] = queue.SimpleQueue()
        self._last_tick = -1
        self.memories = StoredMemories(
            service.repository,
            {**preset_parameters(service.settings.mran_preset), **service.settings.mran_params},
        )
        self._followed: set[int] = set()

    # -- life cycle ------------------------------------------------------------------------
    def start(self) -> None:
        """Start viser, guard its door, build the scene and start the update thread."""
        if self.server is not None:
            raise SceneError("scene already started")
        description = self.service.cell.description
        # viser prints its own address, which nobody should open (the scene is reached
        # through /scene/). The redirection is process-wide for this instant: a print of
        # another thread meanwhile goes to the same debug line.
        banner = io.StringIO()
        with contextlib.redirect_stdout(banner):
            server = viser.ViserServer(host=self.host, port=self._port, verbose=False)
        log.debug("viser on loopback port %d: %s", server.get_port(), banner.getvalue().strip())
        self.server = server
        self._guard_door(server)
        # The share button would open a public tunnel to the cell: never in a plant.
        server.gui.configure_theme(show_share_button=False, control_width="small")
        server.scene.set_up_direction("+z")
        # Shadows need extra render passes per frame: on a software renderer they cost more
        # than the rest of the view, for little an operator needs.
        server.scene.configure_default_lights(cast_shadow=False)
        add_static_scene(server, description)
        set_overview_camera(server, description)
        self.fr = RobotView(server, "fr", description.fr_urdf, description.fr_base)
        self.gr = RobotView(server, "gr", description.gr_urdf, description.gr_base)
        self.tool_body = ToolBody(server)
        self.camera = CameraView(server)
        self.trail = ToolTrail(server)
        self.sight = SightLine(SightBlockers(self.gr, description.structure_urdf, description.structure_base))
        self.tools = tuple(description.tools)
        region = FieldRegion.of_cell(description)  # the work volume and the taught units
        self.field = FieldLayer(region, self.field_interval)
        self.viewpoint = ViewpointLayer(region, self.field_interval)
        server.on_client_connect(self._on_connect)
        server.on_client_disconnect(lambda client: self._arrivals.put(client.client_id))
        self._step()  # a first picture before any browser connects
        self._thread.start()

    def _guard_door(self, server: viser.ViserServer) -> None:
        """Check every websocket's admission before viser reads a message of it.

        viser has no public hook for this: its websocket server (``_websock_server``)
        calls connect callbacks with the new connection registered in
        ``_live_connections``, before it starts reading the client's messages. Without
        those internals the scene refuses to start rather than run unguarded.
        """
        door = getattr(server, "_websock_server", None)
        if (
            door is None
            or not isinstance(getattr(door, "_live_connections", None), dict)
            or (not callable(getattr(door, "on_client_connect", None)))
        ):
            server.stop()
            self.server = None
            raise SceneError(
                "this viser version offers no connection hook: the scene would be "
                "open to every local process, so it does not start"
            )

        async def check_admission(connection: Any) -> None:
            websocket = door._live_connections[connection.client_id]  # KeyError: refused
            viewer = self.admissions.take(websocket.request.headers.get(ADMISSION_HEADER))
            if viewer is None:
                self.refused += 1
                log.warning(
                    "scene: refused a websocket without an admission from %s", websocket.remote_address
                )
                await websocket.close(REFUSED_CLOSE_CODE, "the scene is reached through the console")
                return
            self._viewers[connection.client_id] = viewer

        door.on_client_connect(check_admission)
        door.disconnect_all_clients()  # any that slipped in before the hook was in place

    def stop(self) -> None:
        """Stop the update thread and viser."""
        self._thread.stop()
        if self.server is not None:
            self.server.stop()

    @property
    def port(self) -> int:
        """The port viser listens on (after :meth:`start`)."""
        if self.server is None:
            raise SceneError("scene not started")
        return self.server.get_port()

    @property
    def running(self) -> bool:
        """Whether the update thread is alive."""
        return self._thread.running

    def stats(self) -> ThreadStats:
        """Update count, CPU and wall time of the scene thread."""
        return self._thread.stats()

    def reset_stats(self) -> None:
        """Start the thread's figures afresh."""
        self._thread.reset_stats()

    # -- clients ---------------------------------------------------------------------------
    def admit(self, viewer: SceneViewer) -> str:
        """A one-time key for the ``X-Scene-Admission`` header of one websocket to viser."""
        return self.admissions.admit(viewer)

    def _on_connect(self, client: viser.ClientHandle) -> None:
        viewer = self._viewers.pop(client.client_id, None)
        if viewer is not None:  # never None: the door closed those without an admission
            self._arrivals.put((client, viewer))

    def _admit_clients(self) -> None:
        while True:
            try:
                arrival = self._arrivals.get_nowait()
            except queue.Empty:
                return
            if isinstance(arrival, int):
                self.followers.remove_client(arrival)
                self.field.remove_client(arrival)
                self.sight.remove_client(arrival)
                self.viewpoint.remove_client(arrival)
                self.controls.pop(arrival, None)
                continue
            client, viewer = arrival
            if viewer.view == "camera":  # a clean camera image: no GUI, no field
                self.followers.add_client(client, True, toggle=False)
                continue
            controls = ClientControls(client, self.tools, viewer, colour_limit(np.zeros(0)))
            controls.offer_operators(self.memories.keys())
            self.controls[client.client_id] = controls
            self.followers.add_client(client, False)
            self.field.add_client(client)
            self.sight.add_client(client)
            self.viewpoint.add_client(client)

    # -- one update ------------------------------------------------------------------------
    def _step(self) -> None:
        state = self.service.control.state()
        if state is None or self.server is None:
            return
        snapshot = state.snapshot
        now = time.monotonic()
        self._admit_clients()
        trail = any(c.shows()[2] for c in self.controls.values())
        with self.server.atomic():
            if snapshot.tick != self._last_tick:
                self._draw_motion(snapshot, now)
                self._last_tick = snapshot.tick
            self.trail.set_visible(trail)
            self.trail.draw()
        if self.memories.refresh(now):
            keys = self.memories.keys()
            for controls in self.controls.values():
                controls.offer_operators(keys)
        self._update_fields(state, now)
        self._update_followers()

    def _draw_motion(self, snapshot: LoopSnapshot, now: float) -> None:
        cell = snapshot.report.cell
        self.fr.update(cell.fr_q)
        gr_moved = self.gr.update(cell.gr_q)
        tool = self.service.cell.description.tools.get(snapshot.tool)
        if tool is not None and (gr_moved or tool != self.tool_body.tool):
            self.tool_body.update(self.gr.world_transform("tool"), tool)
        self.camera.update(
            self.fr.world_transform("camera"),
            cell.zoom_distance,
            snapshot.report.learned_offset,
            cell.target_position,
        )
        self.trail.add(now, cell.tool_position)
        self.sight.follow(cell)

    def _update_fields(self, state: CoreState, now: float) -> None:
        snapshot, memories = state.snapshot, self.memories
        live = (snapshot.operator, snapshot.tool)
        cell = snapshot.report.cell
        reference = functools.partial(
            nominal_camera, cell.camera_position, cell.target_position, cell.viewpoint_offset
        )
        for client_id, controls in list(self.controls.items()):
            key = controls.selected_key(*live)
            # The live key's committed revision comes with each state; the others' with
            # the last look at the database.
            revision = state.memory.committed_revision if key == live else memories.revision(key)
            networks = functools.cache(functools.partial(memories.networks, key))  # read once
            picture = self.field.update(
                client_id, key, revision, functools.partial(_zoom_network, networks), now
            )
            if picture is not None:
                controls.describe_field(picture.title, picture.legend)
            view = self.viewpoint.update(client_id, key, revision, networks, reference, now)
            if view is not None:
                controls.describe_viewpoint(view.legend)

    def _update_followers(self) -> None:
        """Viewports that look through the camera follow it and hide the field overlay."""
        following = self.followers.following()
        if self.server is None:  # stopped
            return
        clients = self.server.get_clients()
        for client_id, controls in self.controls.items():
            points, units, _ = controls.shows()
            overview = client_id not in following
            self.field.show(client_id, points=points and overview, units=units and overview, box=overview)
            self.sight.sync(client_id, controls.shows_sight() and overview)
            self.viewpoint.show(client_id, controls.shows_viewpoint() and overview)
        for client_id in self._followed - following:
            if client_id in clients:
                release_view(clients[client_id])
        for client_id in following:
            if client_id in clients:
                look_through(clients[client_id], self.camera.world_from_camera, self.camera.distance)
        self._followed = following
