"""An ASGI middleware that refuses request bodies over a size limit with 413.

uvicorn has no HTTP body limit of its own (its settings documentation lists none), so a client could make
the service buffer anything. A body whose ``Content-Length`` exceeds the limit is refused before
it is read. Any other body (declared within the limit, or streamed with
``Transfer-Encoding: chunked`` and no length) is read here, counting, before the app is called:
past the limit the middleware answers 413 itself and the app never sees the request, so a refused
request changes nothing; within it the buffered body is handed to the app as one message.

Refusing from inside the app's ``receive`` instead does not work: FastAPI's body parsing catches
the exception and answers 400 "There was an error parsing the body".
"""

from __future__ import annotations

import json

from starlette.types import ASGIApp, Message, Receive, Scope, Send


class BodyLimitMiddleware:
    """Refuse HTTP request bodies larger than ``max_bytes`` [bytes] with 413 and a JSON detail."""

    def __init__(self, app: ASGIApp, max_bytes: int) -> None:
        """Wrap ``app``; ``max_bytes`` is the largest body accepted [bytes]."""
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        """Pass the request on with its body read whole, or answer 413."""
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        declared = dict(scope.get("headers") or []).get(b"content-length")
        if declared is not None and declared.isdigit() and int(declared) > self.max_bytes:
            await self._refuse(send)
            return
        parts: list[bytes] = []
        seen = 0  # [bytes] of body read so far
        while True:
            message = await receive()
            if message["type"] != "http.request":  # http.disconnect: the client is gone
                return
            part = message.get("body", b"")
            seen += len(part)
            if seen > self.max_bytes:
                await self._refuse(send)
                return
            parts.append(part)
            if not message.get("more_body", False):
                break
        await self.app(scope, _replay(b"".join(parts), receive), send)

    async def _refuse(self, send: Send) -> None:
        body = json.dumps({"detail": f"request body exceeds {self.max_bytes} bytes"}).encode()
        await send(
            {
                "type": "http.response.start",
                "status": 413,
                "headers": [
                    (b"content-type", b"application/json"),
                    (b"content-length", str(len(body)).encode()),
                ],
            }
        )
        await send({"type": "http.response.body", "body": body})


def _replay(body: bytes, receive: Receive) -> Receive:
    """A ``receive`` that gives ``body`` as one message, then the server's own messages (the
    disconnect a streaming response waits for)."""
    delivered = False

    async def replay_receive() -> Message:
        nonlocal delivered
        if not delivered:
            delivered = True
            return {"type": "http.request", "body": body, "more_body": False}
        return await receive()

    return replay_receive
