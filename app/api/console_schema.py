"""The console's websocket contract as JSON Schema, generated from :mod:`app.api.messages`.

``static/protocol.schema.json`` holds it (a test fails when it is stale), so that the
console, docs/protocol.md and any other client read the one contract the server validates
against. Regenerate it with ``python -m app.api.console_schema``.
"""

from __future__ import annotations

import json
from typing import Annotated, Any

from pydantic import Field, TypeAdapter

from app.api.messages import (
    AckMessage,
    ClientMessage,
    ControlMessage,
    ErrorMessage,
    InputChannelMessage,
    StateMessage,
)
from app.resources import STATIC_DIR

SCHEMA_FILE = "protocol.schema.json"  # in static/

ServerMessage = Annotated[
    StateMessage | AckMessage | ControlMessage | ErrorMessage | InputChannelMessage,
    Field(discriminator="type"),
]


def console_schema() -> dict[str, Any]:
    """The JSON Schema of the messages each way: ``client_to_server`` and ``server_to_client``."""
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "Learning camera console websocket (/ws)",
        "description": "Generated from app/api/messages.py by python -m app.api.console_schema; "
        "docs/protocol.md says when each message is sent.",
        "client_to_server": TypeAdapter(ClientMessage).json_schema(),
        "server_to_client": TypeAdapter(ServerMessage).json_schema(mode="serialization"),
    }


def schema_text() -> str:
    """The schema as the file holds it (sorted keys, two-space indents, a final newline)."""
    return json.dumps(console_schema(), indent=2, sort_keys=True, ensure_ascii=False) + "\n"


if __name__ == "__main__":
    (STATIC_DIR / SCHEMA_FILE).write_text(schema_text())
    print(f"wrote {STATIC_DIR / SCHEMA_FILE}")
