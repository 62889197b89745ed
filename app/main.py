"""The FastAPI application: routes, websocket, console page, and the lifespan that runs
the control loop."""

from __future__ import annotations

import asyncio
import sys
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import TYPE_CHECKING

from fastapi import Depends, FastAPI
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse
from fastapi.staticfiles import StaticFiles

from app import resources
from app.api import scene_relay, websocket
from app.api.body_limit import BodyLimitMiddleware
from app.api.connections import ConnectionHub
from app.api.core_errors import core_error_answer
from app.api.deps import current_operator
from app.api.routes import (
    corrections,
    diagnostics,
    estop,
    health,
    login,
    operators,
    populations,
    preferences,
    recordings,
    session,
    state,
    tools,
    video,
)
from app.api.scene_sockets import SCENE_SOCKETS_PER_CONSOLE, SceneSockets
from app.api.session_watch import watch_sessions
from app.api.state_fanout import StateFanout
from app.api.validation_errors import validation_error_answer
from app.api.video_viewers import VideoViewers

if TYPE_CHECKING:
    from app.video.video_recorder import VideoRecorder
from app.runtime.control_port import CoreError
from app.scene import CellScene
from app.service import Service
from app.settings import Settings

SCENE_RATE_HZ = 15.0  # [Hz] scene updates: above the views' 12 fps cap on software rendering
RECORDING_FOLLOW_S = 0.1  # [s] how soon a session's video follows its recording's start and end
MAX_BODY_BYTES = 2 * 1024 * 1024  # an export of a 1000-unit memory is about 0.3 MB


async def follow_recordings(service: Service, recorder: VideoRecorder) -> None:
    """Tell the video recorder which session recording is being made, every 0.1 s."""
    while True:
        state = service.control.state()
        facts = state.recording if state is not None else None
        recorder.follow(facts.file if facts is not None and facts.error is None else None)
        await asyncio.sleep(RECORDING_FOLLOW_S)


def start_video(settings: Settings) -> VideoViewers | None:
    """The camera source and its WebRTC peers, started; None without a camera."""
    if settings.camera_source.strip().lower() == "none":
        return None
    # PyAV and aiortc load only when a camera is configured.
    from app.video.camera_source import CameraSource
    from app.video.source_spec import parse_source
    from app.video.video_peers import IceServer, VideoPeers

    eyes = [settings.camera_source]
    if settings.camera_source_right.strip().lower() != "none":
        eyes.append(settings.camera_source_right)
    source, *right = (
        CameraSource(
            parse_source(eye),
            fps=settings.camera_fps,
            width=settings.camera_width,
            height=settings.camera_height,
            options=settings.camera_options,
            name=name,
        )
        for eye, name in zip(eyes, ("camera-source", "camera-source-right"), strict=False)
    )
    ice = tuple(
        IceServer(
            urls=(s["urls"],) if isinstance(s["urls"], str) else tuple(s["urls"]),
            username=str(s["username"]) if "username" in s else None,
            credential=str(s["credential"]) if "credential" in s else None,
        )
        for s in settings.ice_servers
    )
    peers = VideoPeers(
        source,
        right=right[0] if right else None,
        ice_servers=ice,
        codec=settings.video_codec,
        max_bitrate_bps=settings.video_max_bitrate_kbps * 1000,
        max_peers=settings.video_max_viewers,
    )
    for eye in (source, *right):
        eye.start()
    peers.start()
    return VideoViewers(peers)


def create_app(settings: Settings | None = None) -> FastAPI:
    """Build the application; the service starts in the lifespan, never at import."""
    settings = settings or Settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        # Threads of this process share the GIL: a short switch interval lets the control
        # thread (LCP_CONTROL_PROCESS=false) or the reader of the control process's
        # snapshots in soon after they wake.
        previous = sys.getswitchinterval()
        sys.setswitchinterval(0.0005)
        service = Service.build(settings)
        app.state.service = service
        app.state.hub = hub = ConnectionHub()
        service.start()
        fanout = StateFanout(service, hub)
        app.state.scene_sockets = scenes = SceneSockets(
            SCENE_SOCKETS_PER_CONSOLE * settings.max_sockets_per_operator
        )
        app.state.video = videos = start_video(settings)
        watched_video = videos.watched if videos is not None else tuple
        recorder = None
        if videos is not None and settings.recording:
            from app.video.video_recorder import VideoRecorder  # PyAV: only with a camera

            recorder = VideoRecorder(
                videos.peers.source,
                settings.resolved_recordings_dir,
                fps=settings.camera_fps,
                right=videos.peers.right,
            )
            recorder.start()
        background = [
            asyncio.create_task(fanout.run()),
            asyncio.create_task(
                watch_sessions(service, lambda: (*hub.connections, *scenes.watched, *watched_video()))
            ),
        ]
        if recorder is not None:
            background.append(asyncio.create_task(follow_recordings(service, recorder)))
        # viser on a loopback port of the OS's choosing, reached only through /scene/: it
        # admits no websocket that the relay did not vouch for.
        scene = CellScene(service, rate_hz=SCENE_RATE_HZ)
        scene.start()
        app.state.scene = scene
        try:
            yield
        finally:
            for task in background:
                task.cancel()
            await asyncio.gather(*background, return_exceptions=True)
            if recorder is not None:
                recorder.stop()
            if videos is not None:
                await videos.stop()
                videos.peers.stop()
                for eye in videos.peers.eyes:
                    eye.stop()
            scene.stop()
            service.stop()
            sys.setswitchinterval(previous)

    app = FastAPI(
        title="Learning camera platform",
        summary="Active camera control that learns each operator's preferred view.",
        version="0.1.0",
        lifespan=lifespan,
    )
    app.add_middleware(BodyLimitMiddleware, max_bytes=MAX_BODY_BYTES)
    # Starlette types a handler for any Exception; this one takes the subclass it is for.
    app.add_exception_handler(RequestValidationError, validation_error_answer)  # type: ignore[arg-type]  # see above

    app.add_exception_handler(CoreError, core_error_answer)  # type: ignore[arg-type]  # as above

    for module in (health, login, operators, preferences, populations, corrections, recordings):
        app.include_router(module.router)
    for module in (state, tools, session, estop, diagnostics, video):  # all need a session
        app.include_router(module.router, dependencies=[Depends(current_operator)])
    app.include_router(websocket.router)
    app.include_router(scene_relay.router)
    # The console ships with the package: a missing folder is a broken install and fails here.
    app.mount("/static", StaticFiles(directory=resources.STATIC_DIR), name="static")

    @app.get("/", include_in_schema=False)
    def read_console() -> FileResponse:
        return FileResponse(resources.STATIC_DIR / "index.html")

    return app
