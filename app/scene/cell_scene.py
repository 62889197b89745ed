"""The 3D scene of the cell in viser, updated from the control loop's snapshots.

:class:`CellScene` runs a :class:`viser.ViserServer` on loopback (the service relays its
page and websocket, :mod:`app.api.scene_relay`) and its own thread at 20-30 Hz. That
thread only *reads* ``service.loop.snapshot`` (an immutable object replaced every tick)
and copies memory networks (``PreferenceMemory.network``): it never calls into the
control loop. Per update it redraws the robots that moved, the camera's view cone and
zoom axis, the tool trail and the viewports that look through the camera; the learned
field and the units are redrawn only when the memory's revision of the shown
(operator, tool) changes, and at most every ``field_interval`` seconds while the
operator teaches.
"""

from __future__ import annotations

import ipaddress
import queue
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING

import viser

from app.scene.camera_view import CameraView, look_through, release_view
from app.scene.field_grid import FieldGrid
from app.scene.field_layer import FieldLayer
from app.scene.robot_views import RobotView, ToolBody
from app.scene.scene_controls import CameraFollowers, SceneControls
from app.scene.scene_thread import RateThread, ThreadStats
from app.scene.static_scene import add_static_scene, set_overview_camera
from app.scene.tool_trail import ToolTrail

if TYPE_CHECKING:
    from app.loop.control_loop import LoopSnapshot
    from app.service import Service

OPERATORS_REFRESH_S = 1.0  # [s] between looks at the memory's operators


class SceneError(ValueError):
    """A scene that cannot be made as asked (e.g. a host that is not loopback)."""


def _require_loopback(host: str) -> None:
    if host == "localhost":
        return
    try:
        loopback = ipaddress.ip_address(host).is_loopback
    except ValueError:
        loopback = False
    if not loopback:
        raise SceneError(f"the scene listens on loopback only (127.0.0.1, ::1), got {host!r}")


class CellScene:
    """The viser scene of one service: robots, camera, learned field, units and trail.

    Parameters:
        service: the running service; only ``loop.snapshot``, ``memory`` and ``cell``
            are read.
        host, port: where viser listens; loopback only. ``port=0`` picks a free port;
            viser moves on to the next port if the one asked is taken, so read
            :attr:`port` after :meth:`start`.
        rate_hz: update rate of the scene thread [Hz].
        field_interval: least time between two redraws of the field [s].
        operator_choices: operators whose fields the dropdown offers; None: every
            operator with a memory (see :meth:`set_operator_choices`).
    """

    def __init__(
        self,
        service: Service,
        *,
        host: str = "127.0.0.1",
        port: int = 0,
        rate_hz: float = 25.0,
        field_interval: float = 0.5,
        operator_choices: Sequence[str] | None = None,
    ) -> None:
        _require_loopback(host)
        if not 1.0 <= rate_hz <= 60.0:
            raise SceneError(f"rate_hz must be within [1, 60] Hz, got {rate_hz!r}")
        self.service = service
        self.host, self._port = host, port
        self.rate_hz = rate_hz
        self.field_interval = field_interval  # [s]
        self._operator_choices = operator_choices
        self.server: viser.ViserServer | None = None
        self.followers = CameraFollowers()
        self._thread = RateThread(self._step, rate_hz, name="cell-scene")
        self._follow_ports: set[int] = set()
        # Connects and disconnects arrive on viser's threads; the scene thread applies them.
        self._arrivals: queue.SimpleQueue[tuple[viser.ClientHandle, bool] | int] = queue.SimpleQueue()
        self._last_tick = -1
        self._field_version: tuple[tuple[str, str], int] | None = None
        self._field_drawn_at = -float("inf")
        self._operators_at = -float("inf")
        self._followed: set[int] = set()

    # -- life cycle ------------------------------------------------------------------------
    def start(self) -> None:
        """Start viser, build the scene and start the update thread."""
        if self.server is not None:
            raise SceneError("scene already started")
        description = self.service.cell.description
        server = viser.ViserServer(host=self.host, port=self._port, verbose=False)
        self.server = server
        # The share button would open a public tunnel to the cell: never in a plant.
        server.gui.configure_theme(show_share_button=False)
        server.scene.set_up_direction("+z")
        add_static_scene(server, description)
        set_overview_camera(server, description)
        self.fr = RobotView(server, "fr", description.fr_urdf, description.fr_base)
        self.gr = RobotView(server, "gr", description.gr_urdf, description.gr_base)
        self.tool_body = ToolBody(server)
        self.camera = CameraView(server)
        self.trail = ToolTrail(server)
        self.controls = SceneControls(server, tuple(description.tools), self._operator_choices)
        grid = FieldGrid(description.work_volume_min, description.work_volume_max)
        self.field = FieldLayer(server, grid)
        server.on_client_connect(self._on_connect)
        server.on_client_disconnect(lambda client: self._arrivals.put(client.client_id))
        self._step()  # a first picture before any browser connects
        self._thread.start()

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

    @property
    def thread_native_id(self) -> int | None:
        """OS id of the scene thread (for /proc figures)."""
        return self._thread.native_id

    # -- choices ---------------------------------------------------------------------------
    def set_operator_choices(self, names: Sequence[str] | None) -> None:
        """Operators whose fields may be chosen ([]: the live operator only; None: all)."""
        self._operator_choices = names
        self.controls.set_operator_choices(names)

    def follow_camera(self, client: viser.ClientHandle, follow: bool = True) -> None:
        """Make ``client``'s viewport look through the FR camera (or stop)."""
        self.followers.set(client.client_id, follow)

    def follow_connection_from(self, port: int) -> None:
        """Make the client whose websocket arrives from local ``port`` look through the
        camera when it connects (the relay's ``/scene/camera/`` view)."""
        self._follow_ports.add(port)

    def _on_connect(self, client: viser.ClientHandle) -> None:
        peer = _peer_port(self.server, client.client_id)
        follow = peer is not None and peer in self._follow_ports
        self._follow_ports.discard(peer)
        self._arrivals.put((client, follow))

    def _admit_clients(self) -> None:
        while True:
            try:
                arrival = self._arrivals.get_nowait()
            except queue.Empty:
                return
            if isinstance(arrival, int):
                self.followers.remove_client(arrival)
                self.field.remove_client(arrival)
            else:
                client, follow = arrival
                self.followers.add_client(client, follow)
                self.field.add_client(client)

    # -- one update ------------------------------------------------------------------------
    def _step(self) -> None:
        snapshot = self.service.loop.snapshot
        if snapshot is None or self.server is None:
            return
        now = time.monotonic()
        self._admit_clients()
        with self.server.atomic():
            if snapshot.tick != self._last_tick:
                self._draw_motion(snapshot, now)
                self._last_tick = snapshot.tick
            self.trail.set_visible(self.controls.trail.value)
            self.trail.draw()
        if now - self._operators_at >= OPERATORS_REFRESH_S:
            self.controls.refresh_operators(self.service.memory.keys())
            self._operators_at = now
        self._update_field(snapshot, now)
        self._update_followers()

    def _draw_motion(self, snapshot: LoopSnapshot, now: float) -> None:
        cell = snapshot.report.cell
        self.fr.update(cell.fr_q)
        gr_moved = self.gr.update(cell.gr_q)
        tool = self.service.cell.description.tools.get(snapshot.tool)
        if tool is not None and (gr_moved or tool != self.tool_body.tool):
            self.tool_body.update(self.gr.world_transform("tool"), tool)
        self.camera.update(
            self.fr.world_transform("camera"), cell.zoom_distance,
            snapshot.report.learned_offset, cell.target_position,
        )
        self.trail.add(now, cell.tool_position)

    def _update_field(self, snapshot: LoopSnapshot, now: float) -> None:
        key = self.controls.selected_key(snapshot.operator, snapshot.tool)
        version = (key, self.service.memory.revision(*key))
        if version == self._field_version or now - self._field_drawn_at < self.field_interval:
            return
        network = self.service.memory.network(*key)  # an independent copy
        self.field.draw(network, key[0], key[1], version[1])
        self._field_version, self._field_drawn_at = version, now

    def _update_followers(self) -> None:
        """Viewports that look through the camera follow it and hide the field overlay."""
        following = self.followers.following()
        clients = self.server.get_clients()
        points, units = self.controls.points.value, self.controls.units.value
        for client_id in clients:
            overview = client_id not in following
            self.field.show(client_id, points=points and overview, units=units and overview,
                            box=overview)
        for client_id in self._followed - following:
            if client_id in clients:
                release_view(clients[client_id])
        for client_id in following:
            if client_id in clients:
                look_through(clients[client_id], self.camera.world_from_camera, self.camera.distance)
        self._followed = following


def _peer_port(server: viser.ViserServer | None, client_id: int) -> int | None:
    """The remote port of a client's websocket. viser has no public API for it, so this
    reads its connection table and answers None if that ever changes."""
    try:
        connection = server._websock_server._live_connections[client_id]  # type: ignore[union-attr]
        return int(connection.remote_address[1])
    except (AttributeError, KeyError, IndexError, TypeError):
        return None
