"""``/api/populations``, memory resets and who teaches the population, over REST."""

from __future__ import annotations

import math

import numpy as np
import pytest
from support.app_client import app_client
from support.auth_helpers import TOOL, bearer, login, memory_document, network_with_units

from app.learning.preference_networks import PreferenceNetworks

PLACE = [1.9, 0.0, 1.0]  # [m]


@pytest.fixture
def client(tmp_path):
    with app_client(tmp_path / "a") as test_client:
        login(test_client)
        test_client.post("/api/operators", json={"name": "bob", "password": "bobs-password"})
        test_client.post("/api/operators", json={"name": "carol", "password": "carols-password"})
        yield test_client


def _bob(client) -> dict[str, str]:
    """Bob's Authorization header; the client's own cookie stays the admin's."""
    token = login(client, "bob", "bobs-password")
    login(client)
    return bearer(token)


def _population_of_bob(client) -> dict:
    """Bob's imported memory for the tool, rebuilt into the tool's population."""
    net = network_with_units(5)
    assert (
        client.put(f"/api/preferences/bob/{TOOL}", json=memory_document("bob", TOOL, net)).status_code == 200
    )
    answer = client.post(f"/api/populations/{TOOL}/rebuild")
    assert answer.status_code == 200, answer.text
    return answer.json()


def test_no_population_before_any_memory(client):
    assert client.get("/api/populations").json() == []
    assert client.get(f"/api/populations/{TOOL}").status_code == 404
    assert client.get("/api/populations/no-such-tool").status_code == 404
    answer = client.post(f"/api/preferences/carol/{TOOL}/reset", json={"to": "population"})
    assert answer.status_code == 404 and "no population" in answer.json()["detail"]


def test_a_rebuild_exports_and_imports_like_a_memory(client, tmp_path):
    summary = _population_of_bob(client)
    assert summary["tool"] == TOOL and summary["revision"] == 1 and summary["operators"] == 1
    listed = client.get("/api/populations", headers=_bob(client)).json()  # any operator reads them
    assert [p["revision"] for p in listed] == [1]
    exported = client.get(f"/api/populations/{TOOL}").json()
    assert exported["format"] == "learning-camera/population" and exported["units"] == summary["units"]
    with app_client(tmp_path / "b") as other:
        login(other)
        imported = other.put(f"/api/populations/{TOOL}", json=exported)
        assert imported.status_code == 200 and imported.json()["revision"] == 1
        again = other.get(f"/api/populations/{TOOL}").json()
        grid = np.random.default_rng(0).uniform([1.5, -1, 0.5], [2.5, 1, 1.5], (200, 3))
        a, b = (PreferenceNetworks.from_state(d["network"]) for d in (exported, again))
        np.testing.assert_array_equal([a.predict_one(p) for p in grid], [b.predict_one(p) for p in grid])


def test_bad_population_imports_change_nothing(client):
    _population_of_bob(client)
    good = client.get(f"/api/populations/{TOOL}").json()
    nan = {**good, "network": {**good["network"], "state": {**good["network"]["state"], "bias": math.nan}}}
    cases = [
        ({**good, "tool": "gripper"}, 422),
        ({**good, "format": "learning-camera/memory"}, 422),
        ({**good, "network": {"format": "mran", "version": 99}}, 422),
        ({**good, "units": 2**80}, 422),
    ]
    for document, status in cases:
        assert client.put(f"/api/populations/{TOOL}", json=document).status_code == status
    text = client.put(
        f"/api/populations/{TOOL}", content=_json_with_nan(nan), headers={"content-type": "application/json"}
    )
    assert text.status_code == 422
    assert client.put(f"/api/populations/{TOOL}", json=good, headers=_bob(client)).status_code == 403
    assert client.post(f"/api/populations/{TOOL}/rebuild", headers=_bob(client)).status_code == 403
    assert [p["revision"] for p in client.get("/api/populations").json()] == [1], "nothing stored"


def _json_with_nan(document: dict) -> str:
    import json

    return json.dumps(document)  # NaN as the bare token, as a careless client sends it


def test_a_reset_starts_a_memory_from_the_population_or_empty(client):
    _population_of_bob(client)
    population = client.get(f"/api/populations/{TOOL}").json()
    carol = bearer(login(client, "carol", "carols-password"))
    login(client)
    answer = client.post(f"/api/preferences/carol/{TOOL}/reset", json={"to": "population"}, headers=carol)
    assert answer.status_code == 200 and answer.json()["units"] == population["units"]
    exported = client.get(f"/api/preferences/carol/{TOOL}", headers=carol).json()
    assert exported["origin"] == {"population": 1, "operators": 1}
    assert exported["network"] == population["network"]
    assert (
        client.post(f"/api/preferences/bob/{TOOL}/reset", json={"to": "empty"}, headers=carol).status_code
        == 403
    )
    answer = client.post(f"/api/preferences/carol/{TOOL}/reset", json={"to": "empty"}, headers=carol)
    assert answer.status_code == 200 and answer.json()["units"] == 0
    assert client.get(f"/api/preferences/carol/{TOOL}", headers=carol).status_code == 404
    assert client.post(f"/api/preferences/carol/{TOOL}/reset", json={"to": "nonsense"}).status_code == 422


def test_an_admin_keeps_an_operator_out_of_the_population(client):
    _population_of_bob(client)
    assert (
        client.patch("/api/operators/bob", json={"in_population": False}, headers=_bob(client)).status_code
        == 403
    )
    answer = client.patch("/api/operators/bob", json={"in_population": False})
    assert answer.status_code == 200 and answer.json()["in_population"] is False
    assert client.patch("/api/operators/nobody", json={"in_population": False}).status_code == 404
    assert client.patch("/api/operators/bob", json={"in_population": "maybe"}).status_code == 422
    rebuilt = client.post(f"/api/populations/{TOOL}/rebuild").json()
    assert rebuilt["revision"] == 2 and rebuilt["operators"] == 0 and rebuilt["units"] == 0
    listed = {o["name"]: o["in_population"] for o in client.get("/api/operators").json()}
    assert listed == {"admin": True, "bob": False, "carol": True}


def test_an_imported_memory_keeps_its_origin_and_a_bad_one_is_refused(client):
    document = memory_document("bob", TOOL, network_with_units(3))
    for origin in (
        {"population": 2**80, "operators": 1},
        {"population": -1, "operators": 1},
        {"population": 1},
    ):
        answer = client.put(f"/api/preferences/bob/{TOOL}", json={**document, "origin": origin})
        assert answer.status_code == 422, origin
    assert client.get(f"/api/preferences/bob/{TOOL}").status_code == 404, "nothing stored"
    origin = {"population": 7, "operators": 3}
    assert client.put(f"/api/preferences/bob/{TOOL}", json={**document, "origin": origin}).status_code == 200
    assert client.get(f"/api/preferences/bob/{TOOL}").json()["origin"] == origin
