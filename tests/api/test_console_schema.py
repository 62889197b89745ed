"""The console's contract (``static/protocol.schema.json``) is the one the server speaks:
generated from app/api/messages.py and up to date, and what a real server sends, and what
the console sends, validates against it."""

from __future__ import annotations

import json
import time

import jsonschema
import pytest
from support.console_socket import ConsoleSocket

from app.api.console_schema import SCHEMA_FILE, schema_text
from app.resources import STATIC_DIR


def _schema() -> dict:
    return json.loads((STATIC_DIR / SCHEMA_FILE).read_text())


def test_the_schema_in_static_is_generated_from_the_messages() -> None:
    assert (STATIC_DIR / SCHEMA_FILE).read_text() == schema_text(), (
        "static/protocol.schema.json is stale: run python -m app.api.console_schema"
    )


def test_what_the_console_sends_validates_and_bad_input_does_not() -> None:
    schema = _schema()["client_to_server"]
    good = {
        "type": "input",
        "seq": 7,
        "axes": {"x": 0.5, "y": 0.0, "z": -1.0, "yaw": 0.0, "zoom": 0.0},
        "deadman": True,
    }
    jsonschema.validate(good, schema)
    jsonschema.validate({"type": "estop"}, schema)
    for bad in ({**good, "axes": {**good["axes"], "x": 2.0}}, {"type": "teleport"}, {**good, "seq": "7"}):
        with pytest.raises(jsonschema.ValidationError):
            jsonschema.validate(bad, schema)


@pytest.mark.slow  # a real server
def test_what_a_real_server_sends_validates(server) -> None:
    schema = _schema()["server_to_client"]
    client = ConsoleSocket(server.ws, token=server.login())
    try:
        client.wait_for(lambda s: s["type"] == "state", timeout=15)
        client.set_input(deadman=False)
        deadline = time.monotonic() + 10.0
        while not client.acks and time.monotonic() < deadline:
            time.sleep(0.02)
        client.send_raw("{not json")
        error = client.wait_error()
        second = ConsoleSocket(server.ws, token=server.login())  # takes control: a control notice
        second.take_control()
        deadline = time.monotonic() + 10.0
        while not (client.controls and second.controls) and time.monotonic() < deadline:
            time.sleep(0.02)
        second.close()
    finally:
        client.close()
    for state in client.states[-20:]:
        jsonschema.validate(state, schema)
    jsonschema.validate(error, schema)
    assert client.acks and client.controls
    for control in client.controls:
        jsonschema.validate(control, schema)
