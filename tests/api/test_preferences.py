"""Preferences: who sees what, export → import, refusals that change nothing."""

from __future__ import annotations

import json

import numpy as np
import pytest
from fastapi.testclient import TestClient
from support.app_client import app_client
from support.auth_helpers import ADMIN_PASSWORD, TOOL, bearer, login, memory_document, network_with_units

from app.learning import MRAN
from app.main import create_app
from app.settings import Settings


def _app(tmp_path, name="a"):
    return app_client(tmp_path / name)


@pytest.fixture
def client(tmp_path):
    with _app(tmp_path) as test_client:
        login(test_client)
        test_client.post("/api/operators", json={"name": "bob", "password": "bobs-password"})
        test_client.post("/api/operators", json={"name": "carol", "password": "carols-password"})
        yield test_client


def _grid() -> np.ndarray:
    axes = [np.linspace(lo, hi, n) for lo, hi, n in ((1.7, 2.1, 9), (-0.6, 0.6, 9), (0.5, 1.5, 9))]
    return np.stack(np.meshgrid(*axes), axis=-1).reshape(-1, 3)


def test_import_then_export_round_trips_into_a_fresh_database(client, tmp_path):
    net = network_with_units(40)
    answer = client.put(f"/api/preferences/bob/{TOOL}", json=memory_document("bob", TOOL, net))
    assert answer.status_code == 200 and answer.json()["units"] == 40
    exported = client.get(f"/api/preferences/bob/{TOOL}").json()
    assert exported["format"] == "learning-camera/memory" and exported["version"] == 1
    with _app(tmp_path, "fresh") as other:
        login(other)
        other.post("/api/operators", json={"name": "bob", "password": "bobs-password"})
        assert other.put(f"/api/preferences/bob/{TOOL}", json=exported).status_code == 200
        stored = MRAN.from_state(other.get(f"/api/preferences/bob/{TOOL}").json()["network"])
        grid = _grid()
        np.testing.assert_array_equal(stored.predict_many(grid), net.predict_many(grid))


def test_a_memory_of_1000_units_round_trips(client):
    net = network_with_units(1000)
    document = memory_document("admin", TOOL, net)
    assert len(json.dumps(document)) < 2 * 1024 * 1024
    assert client.put(f"/api/preferences/admin/{TOOL}", json=document).status_code == 200
    exported = client.get(f"/api/preferences/admin/{TOOL}").json()
    assert exported["units"] == 1000
    again = MRAN.from_state(exported["network"])
    grid = _grid()
    np.testing.assert_array_equal(again.predict_many(grid), net.predict_many(grid))


def test_the_running_loop_uses_an_imported_memory(client):
    service = client.app.state.service
    net = network_with_units(30)
    client.put(f"/api/preferences/admin/{TOOL}", json=memory_document("admin", TOOL, net))
    state = service.control.state()  # the import answers once the loop uses it
    assert state.memory.units == 30
    report = state.snapshot.report
    assert report.learned_offset == pytest.approx(net.predict_one(report.position))
    assert client.get("/api/state").json()["memory"]["units"] == 30


def test_operators_see_and_change_only_their_own_memories(client):
    net = network_with_units(5)
    client.put(f"/api/preferences/bob/{TOOL}", json=memory_document("bob", TOOL, net))
    client.put(f"/api/preferences/carol/{TOOL}", json=memory_document("carol", TOOL, net))
    assert {p["operator"] for p in client.get("/api/preferences").json()} == {"bob", "carol"}
    token = login(client, "bob", "bobs-password")
    mine = client.get("/api/preferences", headers=bearer(token)).json()
    assert [p["operator"] for p in mine] == ["bob"]
    assert client.get(f"/api/preferences/carol/{TOOL}").status_code == 403
    theirs = memory_document("carol", TOOL, network_with_units(3))
    assert client.put(f"/api/preferences/carol/{TOOL}", json=theirs).status_code == 403
    assert client.delete(f"/api/preferences/carol/{TOOL}").status_code == 403
    assert client.get(f"/api/preferences/bob/{TOOL}").status_code == 200


@pytest.mark.parametrize(
    ("path", "status"),
    [
        (f"/api/preferences/nobody/{TOOL}", 404),
        ("/api/preferences/admin/welding_torch", 404),
        ("/api/preferences/admin/gripper", 404),  # exists, but has no memory yet
    ],
)
def test_unknown_operator_tool_or_memory_is_404(client, path, status):
    answer = client.get(path)
    assert answer.status_code == status and answer.json()["detail"]


def _corrupt(kind: str) -> dict:
    document = memory_document("bob", TOOL, network_with_units(8))
    state = document["network"]["state"]
    if kind == "missing field":
        del document["network"]["state"]
    elif kind == "wrong shape":
        key = next(k for k, v in state.items() if isinstance(v, list) and v)
        state[key] = state[key][:-1]
    elif kind == "negative width":
        key = next(k for k in state if "sigma" in k or "width" in k)
        state[key] = (-np.abs(np.asarray(state[key], dtype=float))).tolist()
    elif kind == "tiny width":  # positive, but below the network's min_width (1e-6)
        state["widths"][0] = [1e-300] * 3
    elif kind == "no covariance":  # positive variances, an impossible cross-covariance
        covariance = state["covariance"]
        packed = covariance["blocks"][0] if "blocks" in covariance else covariance["packed"]
        packed[1] = 1e6
    elif kind == "wrong format":
        document["format"] = "something-else"
    elif kind == "other key":
        document["operator"] = "carol"
    elif kind == "not a network":
        document["network"] = {"hello": "world"}
    return document


@pytest.mark.parametrize(
    "kind",
    [
        "missing field",
        "wrong shape",
        "negative width",
        "tiny width",
        "no covariance",
        "wrong format",
        "other key",
        "not a network",
    ],
)
def test_corrupt_imports_are_422_and_change_nothing(client, kind):
    good = network_with_units(6)
    client.put(f"/api/preferences/bob/{TOOL}", json=memory_document("bob", TOOL, good))
    before = client.get(f"/api/preferences/bob/{TOOL}").json()
    answer = client.put(f"/api/preferences/bob/{TOOL}", json=_corrupt(kind))
    assert answer.status_code == 422, answer.text
    assert answer.json()["detail"]
    after = client.get(f"/api/preferences/bob/{TOOL}").json()
    assert after["revision"] == before["revision"] and after["network"] == before["network"]


def test_an_import_with_a_width_below_min_width_says_so(client):
    answer = client.put(f"/api/preferences/bob/{TOOL}", json=_corrupt("tiny width"))
    assert answer.status_code == 422
    assert "'widths'" in answer.json()["detail"] and "min_width" in answer.json()["detail"]
    assert client.get(f"/api/preferences/bob/{TOOL}").status_code == 404


@pytest.mark.parametrize("bad", ["NaN", "Infinity", "1e400"])
def test_non_finite_numbers_in_an_import_are_422(client, bad):
    text = json.dumps(memory_document("bob", TOOL, network_with_units(4)))
    key = '"bias": '
    assert key in text
    start = text.index(key) + len(key)
    end = start + next(i for i, ch in enumerate(text[start:]) if ch in ",}")
    broken = text[:start] + bad + text[end:]
    answer = client.put(
        f"/api/preferences/bob/{TOOL}", content=broken, headers={"content-type": "application/json"}
    )
    assert answer.status_code == 422
    assert client.get(f"/api/preferences/bob/{TOOL}").status_code == 404


def test_oversize_import_is_413(client):
    huge = b'{"pad": "' + b"x" * (3 * 1024 * 1024) + b'"}'
    answer = client.put(
        f"/api/preferences/bob/{TOOL}", content=huge, headers={"content-type": "application/json"}
    )
    assert answer.status_code == 413


def test_forgetting_a_memory_returns_the_nominal_zoom(client):
    net = network_with_units(20)
    client.put(f"/api/preferences/admin/{TOOL}", json=memory_document("admin", TOOL, net))
    assert client.delete(f"/api/preferences/admin/{TOOL}").status_code == 204
    assert client.get(f"/api/preferences/admin/{TOOL}").status_code == 404
    state = client.app.state.service.control.state()
    assert state.memory.units == 0 and state.snapshot.report.learned_offset == 0.0


def test_corrections_are_paged_and_private(client):
    service = client.app.state.service
    from datetime import UTC, datetime

    from app.store.repository import CorrectionRecord, MemoryRecord

    record = MemoryRecord("bob", TOOL, 1, 0, {}, {}, None, datetime.now(UTC))
    rows = [
        CorrectionRecord(datetime.now(UTC), "bob", TOOL, (2.0, 0.0, 1.0), -1.0, -0.02, i) for i in range(1, 8)
    ]
    service.repository.save_memory(record, rows)
    page = client.get("/api/corrections?limit=3&offset=2").json()
    assert page["total"] == 7 and len(page["items"]) == 3
    assert [i["memory_revision"] for i in page["items"]] == [5, 4, 3]
    token = login(client, "carol", "carols-password")
    assert client.get("/api/corrections", headers=bearer(token)).json()["total"] == 0
    assert client.get("/api/corrections?operator=bob", headers=bearer(token)).status_code == 403
    assert client.get("/api/corrections?limit=0").status_code in (401, 422)


def test_revisions_only_grow_through_a_forget_and_a_restart(tmp_path):
    net = network_with_units(5)
    with _app(tmp_path) as first:
        login(first)
        imported = first.put(f"/api/preferences/admin/{TOOL}", json=memory_document("admin", TOOL, net))
        assert first.delete(f"/api/preferences/admin/{TOOL}").status_code == 204
    with _app(tmp_path) as again:
        login(again)
        assert again.get(f"/api/preferences/admin/{TOOL}").status_code == 404
        answer = again.put(f"/api/preferences/admin/{TOOL}", json=memory_document("admin", TOOL, net))
        assert answer.json()["revision"] == imported.json()["revision"] + 2, "import, forget, import"


def test_an_import_at_one_cell_is_never_hidden_by_another_cells_newer_revision(tmp_path):
    shared = {"database_url": f"sqlite:///{tmp_path / 'site.sqlite3'}"}
    settings = [
        Settings(data_dir=tmp_path / name, admin_password=ADMIN_PASSWORD, **shared) for name in ("a", "b")
    ]
    with TestClient(create_app(settings[0])) as a, TestClient(create_app(settings[1])) as b:
        login(a)
        login(b)
        for units in (3, 4):  # B's two imports: revisions 1 and 2, unseen by A
            b.put(
                f"/api/preferences/admin/{TOOL}",
                json=memory_document("admin", TOOL, network_with_units(units)),
            )
        ours = network_with_units(6)
        answer = a.put(f"/api/preferences/admin/{TOOL}", json=memory_document("admin", TOOL, ours))
        assert answer.status_code == 200 and answer.json()["revision"] == 3
        exported = b.get(f"/api/preferences/admin/{TOOL}").json()
        assert exported["revision"] == 3 and exported["units"] == 6, "what A reported is stored"
        live = a.app.state.service.control.state().memory
        assert live.units == 6 and live.committed_revision == 3
