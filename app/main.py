"""The FastAPI application: routes, websocket, console page, and the lifespan that runs
the control loop."""

from __future__ import annotations

import asyncio
import sys
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import Depends, FastAPI
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse
from fastapi.staticfiles import StaticFiles

from app import resources
from app.api import scene_relay, websocket
from app.api.body_limit import BodyLimitMiddleware
from app.api.camera_video import CameraVideo
from app.api.connections import ConnectionHub
from app.api.core_errors import core_error_answer
from app.api.deps import current_operator
from app.api.input_channels import InputChannels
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
from app.runtime.control_port import CoreError
from app.scene import CellScene
from app.service import Service
from app.settings import Settings

SCENE_RATE_HZ = 15.0  # [Hz] scene updates: above the views' 12 fps cap on software rendering
MAX_BODY_BYTES = 2 * 1024 * 1024  # an export of a 1000-unit memory is about 0.3 MB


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
        app.state.input_channels = channels = InputChannels(service, asyncio.get_running_loop())
        app.state.video = camera = CameraVideo.start(settings, channels)
        background = [
            asyncio.create_task(fanout.run()),
            asyncio.create_task(
                watch_sessions(
                    service, lambda: (*hub.connections, *scenes.watched, *camera.viewers.watched())
                )
            ),
            asyncio.create_task(camera.follow_recordings(service)),
        ]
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
            await camera.stop()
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
