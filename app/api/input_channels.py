"""The consoles' joystick input on their WebRTC peers' unordered data channels.

A console that has a WebRTC peer (``POST /api/video/offer``; without a camera the peer
carries this channel only) opens a data channel labelled ``input`` on it, unordered and
without retransmits, and binds it to its websocket connection with an ``input_channel``
message on that websocket. Only a peer of the connection's own session can be bound, so
the binding is as authenticated as the websocket. From then on the console sends every
input message, and an e-stop, by both paths: a datagram lost on a poor line costs one
sample, never holds the ones behind it as TCP does (:mod:`app.api.input_submission` takes
whichever copy is first).

The channel's messages are read in the peers' thread. An e-stop is latched there, at once,
without waiting on the web server's loop; input is handed to that loop, where the
connections live. Invalid messages are dropped (the channel has no error path: the same
input comes by the websocket, which answers it), and a peer that sends
``MAX_CONSECUTIVE_ERRORS`` of them in a row is closed.
"""

from __future__ import annotations

import asyncio
import logging
from typing import TYPE_CHECKING

from pydantic import TypeAdapter, ValidationError

from app.api.connections import Connection
from app.api.input_submission import submit_input
from app.api.messages import ChannelMessage, EstopMessage, InputMessage
from app.service import Service

if TYPE_CHECKING:
    from app.video.video_peers import VideoPeers

log = logging.getLogger(__name__)
MAX_CONSECUTIVE_ERRORS = 10
_channel_message: TypeAdapter[InputMessage | EstopMessage] = TypeAdapter(ChannelMessage)


class InputChannels:
    """Which peer's input channel feeds which websocket connection, on the web loop."""

    def __init__(self, service: Service, loop: asyncio.AbstractEventLoop) -> None:
        self.service = service
        self.loop = loop  # the web server's loop, where the connections live
        self.peers: VideoPeers | None = None  # set once the peers are started
        self._owners: dict[str, tuple[str, str]] = {}  # peer id → (operator, session digest)
        self._bound: dict[str, Connection] = {}  # peer id → the connection it feeds
        self._errors: dict[str, int] = {}  # peer id → invalid messages in a row

    def admit(self, peer_id: str, operator: str, session: str) -> None:
        """A peer was answered for ``operator``'s session (token digest ``session``)."""
        self._forget_closed()
        self._owners[peer_id] = (operator, session)

    def bind(self, peer_id: str, connection: Connection) -> str | None:
        """Feed ``connection`` from the peer's channel too; why not, if it cannot."""
        owner = self._owners.get(peer_id)
        if owner is None or self.peers is None or not self.peers.alive(peer_id):
            return f"no open WebRTC peer {peer_id}: make an offer first"
        if owner[1] != connection.session:
            return f"peer {peer_id} belongs to another session"
        self.unbind(connection)
        previous = self._bound.get(peer_id)
        if previous is not None:
            previous.input_peer = None
        self._bound[peer_id] = connection
        connection.input_peer = peer_id
        return None

    def unbind(self, connection: Connection) -> None:
        """The connection is gone (or rebinds): its peer's input goes nowhere."""
        if connection.input_peer is not None and self._bound.get(connection.input_peer) is connection:
            del self._bound[connection.input_peer]
        connection.input_peer = None

    def _forget_closed(self) -> None:
        alive = self.peers.alive if self.peers is not None else (lambda _peer: False)
        for peer_id in [p for p in self._owners if not alive(p)]:
            self._owners.pop(peer_id, None)
            self._errors.pop(peer_id, None)
            connection = self._bound.pop(peer_id, None)
            if connection is not None and connection.input_peer == peer_id:
                connection.input_peer = None

    # -- in the peers' thread ---------------------------------------------------------------
    def receive(self, peer_id: str, text: str) -> None:
        """One message on a peer's input channel (called in the peers' thread)."""
        owner = self._owners.get(peer_id)
        if owner is None:
            return
        limit = self.service.settings.max_message_bytes
        message = None
        if len(text) <= limit and len(text.encode()) <= limit:
            try:
                message = _channel_message.validate_json(text)
            except ValidationError:
                message = None
        if message is None:
            errors = self._errors.get(peer_id, 0) + 1
            self._errors[peer_id] = errors
            if errors >= MAX_CONSECUTIVE_ERRORS and self.peers is not None:
                log.warning("%s's input channel sent %d invalid messages: peer closed", owner[0], errors)
                self.peers.close(peer_id)
            return
        self._errors[peer_id] = 0
        if isinstance(message, EstopMessage):  # anyone may stop, and nothing waits for the web loop
            self.service.control.estop(f"e-stop from {owner[0]}'s console", by=owner[0])
        else:
            self.loop.call_soon_threadsafe(self._apply, peer_id, message)

    # -- on the web loop --------------------------------------------------------------------
    def _apply(self, peer_id: str, message: InputMessage) -> None:
        connection = self._bound.get(peer_id)
        if connection is None or connection.ended.is_set() or connection.input_peer != peer_id:
            return
        connection.channel_inputs += 1
        submit_input(self.service, connection, message)
