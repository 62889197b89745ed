"""The request body limit over a real socket: declared (Content-Length) and chunked bodies.

The served app (uvicorn on loopback, :mod:`served_app`) refuses a body over
``MAX_BODY_BYTES`` with 413 and a JSON detail whether the client declares its length or
streams it with ``Transfer-Encoding: chunked``, and a refused import changes nothing.
"""

from __future__ import annotations

import json
from collections.abc import Iterator

import httpx
import pytest
from support.auth_helpers import TOOL, memory_document, network_with_units
from support.served_app import ServerProcess, start_server

from app.main import MAX_BODY_BYTES

pytestmark = pytest.mark.slow  # a real server

CHUNK_BYTES = 64 * 1024  # [bytes] per chunk of a streamed body
DETAIL = f"request body exceeds {MAX_BODY_BYTES} bytes"


@pytest.fixture(scope="module")
def served(tmp_path_factory) -> Iterator[ServerProcess]:
    """One served app for the module, with an admin session."""
    running = start_server(tmp_path_factory.mktemp("body-limit") / "data")
    yield running
    running.stop()


@pytest.fixture
def admin(served) -> httpx.Client:
    """A client of the served app, logged in as the admin."""
    with httpx.Client(
        base_url=served.http, timeout=30.0, headers={"Authorization": f"Bearer {served.login()}"}
    ) as client:
        yield client


def _chunks(body: bytes) -> Iterator[bytes]:
    """``body`` in pieces; httpx sends a generator body with ``Transfer-Encoding: chunked``."""
    for start in range(0, len(body), CHUNK_BYTES):
        yield body[start : start + CHUNK_BYTES]


def _import_chunked(client: httpx.Client, body: bytes) -> httpx.Response:
    request = client.build_request(
        "PUT",
        f"/api/preferences/admin/{TOOL}",
        content=_chunks(body),
        headers={"content-type": "application/json"},
    )
    assert request.headers["transfer-encoding"] == "chunked"
    assert "content-length" not in request.headers
    return client.send(request)


def _document(units: int, seed: int) -> bytes:
    return json.dumps(memory_document("admin", TOOL, network_with_units(units, seed))).encode()


def test_a_small_chunked_import_is_applied(admin):
    body = _document(6, seed=1)
    assert len(body) < MAX_BODY_BYTES
    answer = _import_chunked(admin, body)
    assert answer.status_code == 200, answer.text
    exported = admin.get(f"/api/preferences/admin/{TOOL}").json()
    assert exported["revision"] == answer.json()["revision"] and exported["units"] == 6
    assert exported["network"]["state"] == json.loads(body)["network"]["state"]


def test_an_oversized_chunked_import_is_413_and_changes_nothing(admin):
    assert _import_chunked(admin, _document(5, seed=2)).status_code == 200
    before = admin.get(f"/api/preferences/admin/{TOOL}").json()
    # A valid document of other units, padded with JSON whitespace to 5 MB: applied if read.
    body = _document(7, seed=3)
    body += b" " * (5_000_000 - len(body))
    answer = _import_chunked(admin, body)
    assert answer.status_code == 413, answer.text
    assert answer.headers["content-type"] == "application/json"
    assert answer.json() == {"detail": DETAIL}
    after = admin.get(f"/api/preferences/admin/{TOOL}").json()
    assert after["revision"] == before["revision"] and after["network"] == before["network"]
    assert after["units"] == 5


def test_an_oversized_declared_body_is_413_with_the_same_detail(admin):
    before = admin.get(f"/api/preferences/admin/{TOOL}")
    body = b"{" + b" " * (MAX_BODY_BYTES + 1) + b"}"
    answer = admin.put(
        f"/api/preferences/admin/{TOOL}", content=body, headers={"content-type": "application/json"}
    )
    assert answer.status_code == 413 and answer.json() == {"detail": DETAIL}
    after = admin.get(f"/api/preferences/admin/{TOOL}")
    assert after.status_code == before.status_code and after.json().get("revision") == before.json().get(
        "revision"
    )
