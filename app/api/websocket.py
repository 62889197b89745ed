"""``/ws``: joystick input in, state out (protocol: docs/protocol.md).

The handshake needs a session (cookie or ``Authorization: Bearer``) and, when the client
sends an ``Origin`` (browsers do), one on the allow-list: the service's own origin and
``LCP_ALLOWED_ORIGINS``. CORS does not cover websockets, so this check is the only guard
against another site's page driving the robots with the operator's cookie. Both are the
route's dependency :func:`app.api.authentication.current_session` (the Origin first; a
refusal closes the handshake with 1008), the same check as the REST routes'.

An account may hold ``LCP_MAX_SOCKETS_PER_OPERATOR`` connections at once; one more is
accepted and closed at once with ``TOO_MANY_CONNECTIONS`` (4429) and a reason saying so.

Each connection runs two tasks: a reader that validates every message and hands good
input to the control loop (:mod:`app.api.input_submission`: each ``seq`` once, whether it
came here first or on the connection's WebRTC input channel, bound with an
``input_channel`` message, :mod:`app.api.input_channels`), and a writer that sends, as
soon as they arrive, acks of applied input and control notices, then the newest state
the app's one state producer offered it (:mod:`app.api.state_fanout`: built once per
period for every connection). A
client that does not take a message within ``SEND_TIMEOUT_S`` is dropped with 1013 (try
again later): no backlog grows for a reader that stopped. A bad message is answered with
an ``error`` and changes nothing; after ``MAX_CONSECUTIVE_ERRORS`` in a row the connection
is closed with 1008. The loop is told at once when the controlling connection goes, with
or without a close frame.

The session is checked for the connection's whole life, not only at the handshake: the
app's session watch (:mod:`app.api.session_watch`) looks up every open connection's
session in one query four times a second, so that a logout on any service that shares the
database, an expiry or the removal of the operator ends the connection within a second;
a logout through this service ends it at once (:meth:`ConnectionHub.end_session`). An
ended session halts the robots first (if the connection controls them), then closes the
socket with 1008; nothing the connection sends is applied after that.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time

from fastapi import APIRouter, WebSocket, WebSocketDisconnect
from pydantic import TypeAdapter, ValidationError

from app.accounts.tokens import token_digest
from app.api.authentication import CurrentSession
from app.api.connections import Connection, ConnectionHub
from app.api.input_channels import InputChannels
from app.api.input_submission import submit_input
from app.api.messages import (
    AckMessage,
    BindInputChannelMessage,
    ClientMessage,
    ControlMessage,
    ErrorMessage,
    EstopMessage,
    InputChannelMessage,
    InputMessage,
    ReleaseControlMessage,
    TakeControlMessage,
)
from app.runtime.control_port import SetControllerConnected, SetOperator
from app.service import Service

log = logging.getLogger(__name__)
router = APIRouter()
MAX_CONSECUTIVE_ERRORS = 10
OBSERVER_NOTICE_INTERVAL = 1.0  # [s] between notices to an observer that tries to move
SEND_TIMEOUT_S = 2.0  # [s] a client that takes longer to take one message is dropped
TOO_MANY_CONNECTIONS = 4429  # close code: the account has LCP_MAX_SOCKETS_PER_OPERATOR open
TOO_SLOW = 1013  # close code "try again later" (RFC 6455, 7.4.1): the client read too slowly
TOO_SLOW_REASON = "the console read too slowly and was dropped: reconnect"
MAX_REASON_CHARS = 120  # a close reason must fit a control frame's 123 bytes
_client_message = TypeAdapter(ClientMessage)


def describe(error: ValidationError) -> str:
    """A short, readable account of what was wrong with a message."""
    parts = []
    for item in error.errors()[:3]:
        where = ".".join(str(p) for p in item["loc"]) or "message"
        parts.append(f"{where}: {item['msg']}")
    return "; ".join(parts)


@router.websocket("/ws")
async def joystick_socket(websocket: WebSocket, session: CurrentSession) -> None:
    """The console's live connection (``session``: allowed Origin and a valid session)."""
    service: Service = websocket.app.state.service
    hub: ConnectionHub = websocket.app.state.hub
    token, operator = session.token, session.operator
    await websocket.accept()
    cap = service.settings.max_sockets_per_operator
    if hub.count_of(operator.name) >= cap:
        log.warning("%s has %d console connections open: refused one more", operator.name, cap)
        reason = f"{operator.name} has {cap} console connections open, the most allowed: close one"
        await websocket.close(code=TOO_MANY_CONNECTIONS, reason=reason[:MAX_REASON_CHARS])
        return
    connection = hub.join(operator.name, operator.role, token_digest(token))
    if connection.controller:
        _hand_over(service, connection)
    loop = asyncio.get_running_loop()

    channels: InputChannels = websocket.app.state.input_channels

    def on_ack(seq: int, tick: int) -> None:  # called in the control (or its reader) thread
        if connection.controller:
            text = AckMessage(
                seq=seq,
                tick=tick,
                received=connection.inputs_applied,
                channel_received=connection.channel_inputs,
            ).model_dump_json()
            loop.call_soon_threadsafe(connection.send_later, text)
            peer = connection.input_peer
            if peer is not None and channels.peers is not None:  # an ack by each path
                channels.peers.send(peer, text)

    service.control.add_ack_listener(on_ack)
    writer = asyncio.create_task(_write(websocket, connection))
    reader = asyncio.create_task(_read(websocket, service, hub, connection))
    ended = asyncio.create_task(connection.ended.wait())
    try:
        await asyncio.wait({reader, ended, writer}, return_when=asyncio.FIRST_COMPLETED)
        if connection.ended.is_set():
            _leave(service, hub, connection)  # halt before anything else
            writer.cancel()
            with contextlib.suppress(Exception):
                await websocket.close(code=1008, reason="the session has ended: log in again")
        elif writer.done() and not writer.cancelled() and isinstance(writer.exception(), TimeoutError):
            _leave(service, hub, connection)
            log.warning("%s's console read too slowly: connection dropped", operator.name)
            with contextlib.suppress(Exception):
                await asyncio.wait_for(websocket.close(code=TOO_SLOW, reason=TOO_SLOW_REASON), SEND_TIMEOUT_S)
    finally:
        service.control.remove_ack_listener(on_ack)
        channels.unbind(connection)
        for task in (reader, ended, writer):
            task.cancel()
        for task in (reader, ended, writer):
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task
        _leave(service, hub, connection)


def _leave(service: Service, hub: ConnectionHub, connection: Connection) -> None:
    """Forget ``connection``; the robots halt at once if it controlled them."""
    if hub.leave(connection):
        service.control.send(SetControllerConnected(False))


def _hand_over(service: Service, connection: Connection) -> None:
    """The loop now serves ``connection``'s operator; its input starts afresh."""
    service.control.send(SetOperator(connection.operator))
    service.control.send(SetControllerConnected(False))  # forget the previous holder's input
    service.control.send(SetControllerConnected(True))


async def _read(websocket: WebSocket, service: Service, hub: ConnectionHub, connection: Connection) -> None:
    limit = service.settings.max_message_bytes
    errors = 0
    while True:
        try:
            message = await websocket.receive()
        except (WebSocketDisconnect, RuntimeError):
            return
        if message["type"] == "websocket.disconnect":
            return
        text = message.get("text")
        problem = None
        if text is None:
            problem = "messages must be JSON text"
        elif len(text.encode()) > limit:
            problem = f"message of {len(text.encode())} bytes exceeds the {limit}-byte limit"
        else:
            try:
                parsed = _client_message.validate_json(text)
            except ValidationError as error:
                problem = describe(error)
            else:
                problem = await _apply(websocket, service, hub, connection, parsed)
                if problem is None:
                    errors = 0
                    continue
        errors += 1
        await websocket.send_text(ErrorMessage(message=problem).model_dump_json())
        if errors >= MAX_CONSECUTIVE_ERRORS:
            await websocket.close(code=1008, reason="too many invalid messages")
            return


async def _apply(
    websocket: WebSocket, service: Service, hub: ConnectionHub, connection: Connection, message
) -> str | None:
    """Carry out a valid message; returns why it was refused, if it was."""
    if isinstance(message, EstopMessage):
        service.control.estop(
            f"e-stop from {connection.operator}'s console",  # anyone may stop
            by=connection.operator,
        )
    elif connection.ended.is_set():
        return None  # the session is over: nothing but an e-stop is applied
    elif isinstance(message, TakeControlMessage):
        previous = hub.take(connection)
        if previous is not None or connection.controller:
            _hand_over(service, connection)
            if previous is not None:
                previous.send_later(
                    ControlMessage(
                        controller=False,
                        holder=connection.operator,
                        message=f"{connection.operator} took control",
                    ).model_dump_json()
                )
            connection.send_later(
                ControlMessage(
                    controller=True, holder=connection.operator, message="you control the robots"
                ).model_dump_json()
            )
    elif isinstance(message, ReleaseControlMessage):
        if hub.release(connection):
            service.control.send(SetControllerConnected(False))
            connection.send_later(
                ControlMessage(
                    controller=False, holder=None, message="you released control"
                ).model_dump_json()
            )
    elif isinstance(message, BindInputChannelMessage):
        channels: InputChannels = websocket.app.state.input_channels
        problem = channels.bind(message.peer, connection)
        if problem is not None:
            return problem
        connection.send_later(InputChannelMessage(peer=message.peer).model_dump_json())
    elif isinstance(message, InputMessage):
        if message.seq <= connection.last_seq:
            return (
                f"input seq {message.seq} is not newer than {connection.last_seq}, the last "
                "one accepted: refused"
            )
        connection.last_seq = message.seq
        if connection.controller:
            submit_input(service, connection, message)  # unless the channel's came first
        else:
            await _tell_observer(websocket, connection, message)
    return None


async def _tell_observer(websocket: WebSocket, connection: Connection, message) -> None:
    """An observer's input is valid but not applied: say so when it tries to move,
    at most once a second (consoles send heartbeats while observing; those are fine)."""
    wants_motion = message.deadman or any(
        getattr(message.axes, name) != 0.0
        for name in ("x", "y", "z", "yaw", "pitch", "zoom", "view_azimuth", "view_elevation")
    )
    now = time.monotonic()
    if wants_motion and now - connection.last_notice >= OBSERVER_NOTICE_INTERVAL:
        connection.last_notice = now
        text = "this connection observes; take control to move the robots"
        await websocket.send_text(ErrorMessage(message=text).model_dump_json())


async def _write(websocket: WebSocket, connection: Connection) -> None:
    """Send what the connection is handed: its acks and notices in order, then the newest
    state (:mod:`app.api.state_fanout`). A send that takes longer than ``SEND_TIMEOUT_S``
    (a client that stopped reading) raises TimeoutError: the connection is dropped."""
    while True:
        await connection.wake.wait()
        connection.wake.clear()
        while connection.outbox:
            await asyncio.wait_for(websocket.send_text(connection.outbox.popleft()), SEND_TIMEOUT_S)
        text, connection.state_text = connection.state_text, None
        if text is not None:
            await asyncio.wait_for(websocket.send_text(text), SEND_TIMEOUT_S)
