"""How the control core's refusals answer over HTTP: one status per kind of
:class:`~app.runtime.control_port.CoreError` (the runtime knows no HTTP)."""

from __future__ import annotations

from fastapi import Request
from fastapi.responses import JSONResponse

from app.runtime.control_port import CoreError, ErrorKind

#: The HTTP status each kind of failure answers with.
HTTP_STATUS: dict[ErrorKind, int] = {"refused": 409, "not_found": 404, "invalid": 422, "unavailable": 503}


async def core_error_answer(_request: Request, error: CoreError) -> JSONResponse:
    """The answer to a request the core refused, could not carry out, or never got."""
    return JSONResponse({"detail": error.message}, status_code=HTTP_STATUS[error.kind])
