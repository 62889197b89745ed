"""A recorded session played back in a viser scene of its own, for a reviewer without Foxglove.

``learning-camera replay FILE --scene`` reads the recording
(:func:`~app.recording.session_reader.read_session`), builds the cell from the files the
recording carries (its ``cell.toml`` and URDFs, so that a later change of the cell does not
change what the session showed) and draws, as the live scene does, both robots, the tool,
the camera's view cone with its zoom axis and the tool's trail. Its GUI plays and pauses,
sets the speed (¼× to 20×), scrubs through the session with a time slider, and reads out
the tick at the playback time (mode, halt reason, zoom, learned offset, line of sight) and
the last events before it (halts, e-stops and who reset them, hand-overs, tool changes).

The playback clock is wall time times the speed, advanced by a thread at ``rate_hz``; it
starts when the first browser connects and stops at the session's end. viser listens on
loopback only: a recording holds operators' names and the service's settings, and this
scene has no login (reach it from another machine through an SSH tunnel).
"""

from __future__ import annotations

import contextlib
import io
import logging
import math
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path

import viser

from app.kinematics.cell_description import CellDescription, load_cell_description
from app.recording.session_reader import RecordedSession, RecordedTick
from app.scene.camera_view import CameraView
from app.scene.loopback_host import is_loopback
from app.scene.robot_views import RobotView, ToolBody
from app.scene.scene_thread import RateThread
from app.scene.static_scene import add_static_scene, set_overview_camera
from app.scene.tool_trail import ToolTrail

log = logging.getLogger(__name__)
SPEEDS = ("0.25", "0.5", "1", "2", "5", "10", "20")  # playback speeds offered [× real time]
EVENTS_SHOWN = 8  # the last events before the playback time in the GUI
SLIDER_STEP_S = 0.05  # [s]


class PlaybackError(ValueError):
    """A playback that cannot be made as asked (a host that is not loopback, a bad speed)."""


def _require_loopback(host: str) -> None:
    if not is_loopback(host):
        raise PlaybackError(f"the playback listens on loopback only (127.0.0.1, ::1), got {host!r}")


def _speed(value: float) -> float:
    if not 0.01 <= value <= 100.0:  # also refuses NaN
        raise PlaybackError(f"speed must be within [0.01, 100] × real time, got {value!r}")
    return float(value)


class SessionPlayback:
    """Plays one recorded session in a viser server.

    Parameters:
        session: the recording, read.
        host, port: where viser listens; loopback only, ``port=0`` lets the OS pick.
        speed: playback speed [× real time].
        rate_hz: how often the scene is redrawn [Hz].
        clock: the wall clock [s] (monotonic; tests pass their own).
    """

    def __init__(
        self,
        session: RecordedSession,
        *,
        host: str = "127.0.0.1",
        port: int = 0,
        speed: float = 1.0,
        rate_hz: float = 30.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        _require_loopback(host)
        self.session = session
        self.host, self._port = host, port
        self.speed = _speed(speed)
        self.clock = clock
        self.position_s = 0.0  # [s] the playback time, since the session's first tick
        self.playing = False  # until the first browser connects (then from the start)
        self._watched = False
        self.drawn: RecordedTick | None = None  # the tick last drawn
        self.server: viser.ViserServer | None = None
        # The GUI's callbacks (viser's threads), the thread's steps and a caller's: one at a
        # time (re-entrant: setting the slider may call its callback at once).
        self._lock = threading.RLock()
        self._wall = clock()
        self._thread = RateThread(self.step, rate_hz, name="session-playback")
        self._folder = tempfile.TemporaryDirectory(prefix="lcp-playback-")
        self.description: CellDescription = load_cell_description(
            session.write_cell_files(Path(self._folder.name))
        )

    # -- life cycle ------------------------------------------------------------------------
    def start(self) -> None:
        """Start viser, build the scene and its GUI, draw the first tick and start playing."""
        if self.server is not None:
            raise PlaybackError("playback already started")
        banner = io.StringIO()
        with contextlib.redirect_stdout(banner):  # viser prints its address; the CLI says it
            server = viser.ViserServer(host=self.host, port=self._port, verbose=False)
        self.server = server
        server.gui.configure_theme(show_share_button=False, control_width="medium")
        server.scene.set_up_direction("+z")
        server.scene.configure_default_lights(cast_shadow=False)
        description = self.description
        add_static_scene(server, description)
        set_overview_camera(server, description)
        self.fr = RobotView(server, "fr", description.fr_urdf, description.fr_base)
        self.gr = RobotView(server, "gr", description.gr_urdf, description.gr_base)
        self.tool_body = ToolBody(server)
        self.camera = CameraView(server)
        self.trail = ToolTrail(server)
        self._build_gui(server)
        server.on_client_connect(self._on_first_client)
        self._wall = self.clock()
        self.step()
        self._thread.start()

    def stop(self) -> None:
        """Stop the thread and viser; remove the cell's files."""
        self._thread.stop()
        if self.server is not None:
            self.server.stop()
        self._folder.cleanup()

    @property
    def port(self) -> int:
        """The port viser listens on (after :meth:`start`)."""
        if self.server is None:
            raise PlaybackError("playback not started")
        return self.server.get_port()

    def _on_first_client(self, _: viser.ClientHandle) -> None:
        with self._lock:
            if self._watched:
                return
            self._watched = True
        self.play()

    # -- the playback clock ----------------------------------------------------------------
    def play(self) -> None:
        """Play from the current time (from the start again if at the end)."""
        with self._lock:
            self._advance()
            if self.position_s >= self.session.duration_s:
                self.position_s = 0.0
            self.playing = True
            self._wall = self.clock()

    def pause(self) -> None:
        """Hold the current time."""
        with self._lock:
            self._advance()
            self.playing = False

    def seek(self, time_s: float) -> None:
        """Go to ``time_s`` [s] since the session's first tick (clamped to the session)."""
        with self._lock:
            self.position_s = min(max(float(time_s), 0.0), self.session.duration_s)
            self._wall = self.clock()

    def set_speed(self, speed: float) -> None:
        """Play at ``speed`` × real time from now on."""
        speed = _speed(speed)
        with self._lock:
            self._advance()
            self.speed = speed

    def _advance(self) -> None:
        now = self.clock()
        if self.playing:
            self.position_s = min(self.position_s + (now - self._wall) * self.speed, self.session.duration_s)
            if self.position_s >= self.session.duration_s:
                self.playing = False
        self._wall = now

    # -- drawing ---------------------------------------------------------------------------
    def step(self) -> None:
        """Advance the clock and draw the tick at the playback time (the thread's step)."""
        with self._lock:
            self._advance()
            tick = self.session.tick_at(self.position_s)
            if self.server is None:
                return
            with self.server.atomic():
                if tick is not self.drawn:
                    if self.drawn is not None and tick.time_s < self.drawn.time_s:
                        self.trail.clear()  # scrubbed back: the trail starts afresh
                    self._draw(tick)
                self.trail.draw()
            self._update_gui(self.position_s, self.playing, tick)

    def _draw(self, tick: RecordedTick) -> None:
        self.fr.update(tick.fr_q)
        self.gr.update(tick.gr_q)
        tool = self.description.tools.get(tick.tool)
        if tool is not None:
            self.tool_body.update(self.gr.world_transform(self.description.gr_tool_frame), tool)
        self.camera.update(
            self.fr.world_transform(self.description.fr_camera_frame),
            tick.zoom_measured,
            tick.learned_offset,
            tick.tool_position,
        )
        self.trail.add(tick.time_s, tick.tool_position)
        self.drawn = tick

    # -- GUI -------------------------------------------------------------------------------
    def _build_gui(self, server: viser.ViserServer) -> None:
        meta = self.session.metadata
        server.gui.add_markdown(
            f"**Session of {meta.get('operator', '?')}**, tool {meta.get('tool', '?')}  \n"
            f"from {_seconds(meta.get('start', '?'))} to {_seconds(meta.get('end', '?'))}  \n"
            f"{self.session.duration_s:.1f} s; ended by {meta.get('ended_by', 'unknown')}"
        )
        self._play = server.gui.add_button("Pause")
        self._play.on_click(lambda _: self.pause() if self.playing else self.play())
        label = f"{self.speed:g}"
        speeds = SPEEDS if label in SPEEDS else tuple(sorted((*SPEEDS, label), key=float))
        self._speed = server.gui.add_dropdown("Speed (×)", speeds, initial_value=label)
        self._speed.on_update(lambda _: self.set_speed(float(self._speed.value)))
        self._slider = server.gui.add_slider(
            "Time (s)",
            min=0.0,
            max=max(math.ceil(self.session.duration_s / SLIDER_STEP_S), 1) * SLIDER_STEP_S,
            step=SLIDER_STEP_S,
            initial_value=0.0,
        )
        self._slider_shown = 0.0
        self._slider.on_update(self._on_slider)
        self._readout = server.gui.add_markdown("")
        self._events = server.gui.add_markdown("")
        self._events_shown = -1

    def _on_slider(self, _: object) -> None:
        value = float(self._slider.value)
        if abs(value - self._slider_shown) > 1e-9:  # the reviewer moved it, not the playback
            self.seek(value)

    def _update_gui(self, position: float, playing: bool, tick: RecordedTick) -> None:
        self._play.label = "Pause" if playing else "Play"
        shown = round(position / SLIDER_STEP_S) * SLIDER_STEP_S
        if abs(shown - self._slider_shown) > 1e-9:
            self._slider_shown = shown
            self._slider.value = shown  # type: ignore[misc]  # viser: the setter is the subclass's
        reason = f" ({tick.halt_reason})" if tick.halt_reason else ""
        readout = (
            f"**t = {position:.2f} s**, {tick.mode}{reason}  \n"
            f"zoom {tick.zoom_measured:.3f} m (commanded {tick.zoom_commanded:.3f} m, "
            f"learned {100.0 * tick.learned_offset:+.1f} cm)  \n"
            f"line of sight {'clear' if tick.visible else 'blocked'}"
        )
        if readout != self._readout.content:
            self._readout.content = readout
        events = self.session.events_until(position)
        if len(events) != self._events_shown:
            self._events_shown = len(events)
            lines = [f"- {e.time_s:.2f} s, {e.level}: {e.text}" for e in events[-EVENTS_SHOWN:]]
            self._events.content = "**Events**  \n" + ("\n".join(lines) if lines else "none yet")


def _seconds(iso_time: str) -> str:
    """An ISO 8601 time to the second (``2026-12-23T10:00:00``), as it reads in the GUI."""
    return iso_time.split(".")[0].split("+")[0].replace("T", " ")
