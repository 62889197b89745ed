"""The 422 answer to a request that fails validation, safe for any input.

FastAPI's own answer echoes the refused input in each error; JSON has no NaN or
infinity, so a body such as ``{"tool": NaN}`` (which Python's JSON parser accepts) made
that answer unrenderable and the client got a 500 instead of the 422. Here every
non-finite number in the errors is written as text.
"""

from __future__ import annotations

import math
from typing import Any

from fastapi import Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse


def json_safe(value: Any) -> Any:
    """``value`` with every NaN or infinite float (at any depth) replaced by its text."""
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)
    if isinstance(value, dict):
        return {key: json_safe(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(item) for item in value]
    return value


async def validation_error_answer(_request: Request, error: RequestValidationError) -> JSONResponse:
    """422 with the validation errors, whatever the refused input held."""
    return JSONResponse({"detail": json_safe(jsonable_encoder(error.errors()))}, status_code=422)
