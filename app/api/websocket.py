"""``/ws``: joystick input in, state out (protocol: docs/protocol.md).

Each connection runs two tasks: a reader that validates every message and hands good
input to the control loop, and a writer that sends the state at ``state_rate_hz`` and an
``ack`` as soon as the loop has applied an input. A bad message is answered with an
``error`` and changes nothing; after ``MAX_CONSECUTIVE_ERRORS`` in a row the connection is
closed with 1008 (policy violation). The loop is told at once when the controlling
connection goes, with or without a close frame.
"""

from __future__ import annotations

import asyncio
import contextlib
import time

from fastapi import APIRouter, WebSocket, WebSocketDisconnect
from pydantic import TypeAdapter, ValidationError

from app.api.connections import Connection
from app.api.messages import AckMessage, ClientMessage, ErrorMessage, EstopMessage
from app.api.state_view import state_message
from app.loop.joystick import JoystickInput
from app.loop.safety import InputSample
from app.service import Service

router = APIRouter()
MAX_CONSECUTIVE_ERRORS = 10
_client_message = TypeAdapter(ClientMessage)


def describe(error: ValidationError) -> str:
    """A short, readable account of what was wrong with a message."""
    parts = []
    for item in error.errors()[:3]:
        where = ".".join(str(p) for p in item["loc"]) or "message"
        parts.append(f"{where}: {item['msg']}")
    return "; ".join(parts)


@router.websocket("/ws")
async def joystick_socket(websocket: WebSocket) -> None:
    """The console's live connection."""
    service: Service = websocket.app.state.service
    hub = websocket.app.state.hub
    await websocket.accept()
    connection = hub.join(service.loop.operator)
    if connection.controller:
        service.loop.set_controller_connected(True)
    loop = asyncio.get_running_loop()
    acks: asyncio.Queue[tuple[int, int]] = asyncio.Queue(maxsize=256)

    def on_ack(seq: int, tick: int) -> None:  # called in the control thread
        if connection.controller:
            loop.call_soon_threadsafe(_put_latest, acks, (seq, tick))

    service.loop.add_ack_listener(on_ack)
    writer = asyncio.create_task(_write(websocket, service, connection, acks))
    try:
        await _read(websocket, service, connection)
    finally:
        service.loop.remove_ack_listener(on_ack)
        writer.cancel()
        with contextlib.suppress(asyncio.CancelledError, Exception):
            await writer
        if hub.leave(connection):
            service.loop.set_controller_connected(False)


def _put_latest(queue: asyncio.Queue, item: tuple[int, int]) -> None:
    if queue.full():
        queue.get_nowait()
    queue.put_nowait(item)


async def _read(websocket: WebSocket, service: Service, connection: Connection) -> None:
    limit = service.settings.max_message_bytes
    errors = 0
    while True:
        try:
            text = await websocket.receive_text()
        except (WebSocketDisconnect, RuntimeError):
            return
        except KeyError:  # a binary frame
            text = None
        problem = None
        if text is None:
            problem = "messages must be JSON text"
        elif len(text.encode()) > limit:
            problem = f"message of {len(text.encode())} bytes exceeds the {limit}-byte limit"
        else:
            try:
                message = _client_message.validate_json(text)
            except ValidationError as error:
                problem = describe(error)
            else:
                if not _apply(service, connection, message):
                    await _tell_observer(websocket, connection, message)
                errors = 0
                continue
        errors += 1
        await websocket.send_text(ErrorMessage(message=problem).model_dump_json())
        if errors >= MAX_CONSECUTIVE_ERRORS:
            await websocket.close(code=1008, reason="too many invalid messages")
            return


def _apply(service: Service, connection: Connection, message) -> bool:
    """Act on a valid message; False if it was input from an observer (not applied)."""
    if isinstance(message, EstopMessage):
        service.loop.estop("e-stop from the console")  # anyone may stop the robots
        return True
    if not connection.controller:
        return False
    axes = message.axes
    joystick = JoystickInput(axes.x, axes.y, axes.z, axes.yaw, axes.zoom, message.deadman)
    service.loop.submit_input(InputSample(message.seq, joystick, time.monotonic()))
    return True


OBSERVER_NOTICE_INTERVAL = 1.0  # [s] between notices to an observer that tries to move


async def _tell_observer(websocket: WebSocket, connection: Connection, message) -> None:
    """An observer's input is valid but not applied: say so when it tries to move,
    at most once a second (consoles send heartbeats while observing; those are fine)."""
    wants_motion = message.deadman or any(
        getattr(message.axes, name) != 0.0 for name in ("x", "y", "z", "yaw", "zoom")
    )
    now = time.monotonic()
    if wants_motion and now - connection.last_notice >= OBSERVER_NOTICE_INTERVAL:
        connection.last_notice = now
        text = "this connection observes; it cannot move the robots"
        await websocket.send_text(ErrorMessage(message=text).model_dump_json())


async def _write(
    websocket: WebSocket, service: Service, connection: Connection, acks: asyncio.Queue
) -> None:
    hub = websocket.app.state.hub
    period = 1.0 / service.settings.state_rate_hz
    next_state = time.monotonic()
    while True:
        timeout = max(0.0, next_state - time.monotonic())
        try:
            seq, tick = await asyncio.wait_for(acks.get(), timeout)
        except TimeoutError:
            snapshot = service.loop.snapshot
            if snapshot is not None:
                message = state_message(
                    service, snapshot, controller=connection.controller, observers=hub.observers
                )
                await websocket.send_text(message.model_dump_json())
            next_state += period
            if next_state < time.monotonic():
                next_state = time.monotonic() + period
        else:
            await websocket.send_text(AckMessage(seq=seq, tick=tick).model_dump_json())
