"""A deadline for a request's headers: a client that drips them (slowloris) is cut off.

uvicorn times out an idle kept-alive connection, but not one that is still sending its
request line and headers: a client that opens a connection and sends a byte every few
seconds holds it, its buffers and a place in the server's connection count for as long
as it likes, and a few hundred such clients starve real ones (the e-stop's request
among them). :func:`header_deadline_protocol` is uvicorn's h11 protocol with one more
rule: from a connection's first moment, and from the end of each response on a kept-alive
connection, the next request's headers must be complete within ``seconds``; otherwise the
client gets ``408 Request Timeout`` and the connection is closed. Bodies, responses and
websockets after their upgrade are not affected (the websocket's own ping timeout and the
console's send timeout cover those).
"""

from __future__ import annotations

import asyncio
import logging
from typing import Any

import h11
from uvicorn.protocols.http.h11_impl import H11Protocol

log = logging.getLogger(__name__)
_TIMEOUT_BODY = b"request headers took too long: connection closed\n"
TIMEOUT_RESPONSE = (
    b"HTTP/1.1 408 Request Timeout\r\ncontent-type: text/plain; charset=utf-8\r\n"
    b"connection: close\r\ncontent-length: %d\r\n\r\n%s" % (len(_TIMEOUT_BODY), _TIMEOUT_BODY)
)


def header_deadline_protocol(seconds: float) -> type[H11Protocol]:
    """uvicorn's h11 protocol with a ``seconds`` deadline for each request's headers."""

    class HeaderDeadlineProtocol(H11Protocol):
        """H11Protocol that closes a connection whose request headers come too slowly."""

        deadline_s = seconds

        def __init__(self, *args: Any, **kwargs: Any) -> None:
            super().__init__(*args, **kwargs)
            self._header_timer: asyncio.TimerHandle | None = None

        def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]  # uvicorn narrows it to Transport too
            super().connection_made(transport)
            self._arm()

        def data_received(self, data: bytes) -> None:
            super().data_received(data)
            if self.conn.their_state is h11.IDLE:
                self._arm()  # between requests, or headers not complete yet
            else:
                self._disarm()  # the headers are in: uvicorn's own timeouts take over

        def on_response_complete(self) -> None:
            super().on_response_complete()
            self._arm()

        def connection_lost(self, exc: Exception | None) -> None:
            self._disarm()
            super().connection_lost(exc)

        def _arm(self) -> None:
            if self._header_timer is None and not self.transport.is_closing():
                self._header_timer = self.loop.call_later(self.deadline_s, self._too_slow)

        def _disarm(self) -> None:
            if self._header_timer is not None:
                self._header_timer.cancel()
                self._header_timer = None

        def _too_slow(self) -> None:
            self._header_timer = None
            if self.conn.their_state is not h11.IDLE or self.transport.is_closing():
                return
            if self.cycle is not None and not self.cycle.response_complete:
                return  # a response is still being sent on this connection
            log.info("closed a connection whose request headers took over %.0f s", self.deadline_s)
            self.transport.write(TIMEOUT_RESPONSE)
            self.transport.close()

    return HeaderDeadlineProtocol
