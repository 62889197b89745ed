"""Input that used to give a 500 gets a 422 and changes nothing; imports are held to the
unit cap (``LCP_MAX_MEMORY_UNITS``) and the hyper-parameters' bounds."""

from __future__ import annotations

import json

import numpy as np
import pytest
from support.app_client import app_client
from support.auth_helpers import TOOL, memory_document

from app.learning import MRAN
from app.settings import Settings

JSON = {"content-type": "application/json"}
CAP = 60  # a small cap, so that the documents stay small


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    with app_client(
        tmp_path_factory.mktemp("bounded"), logged_in="bearer", max_memory_units=CAP
    ) as test_client:
        yield test_client


def _network(units: int) -> MRAN:
    rng = np.random.default_rng(units)
    return MRAN.from_units(
        rng.uniform([1.8, -0.55, 0.6], [2.05, 0.55, 1.45], (units, 3)),
        np.full((units, 3), 0.1),
        rng.uniform(-0.3, 0.3, units),
        epsilon=0.1,
        kappa=0.4,
        first_width=0.2,
    )


@pytest.mark.parametrize(
    "body",
    [
        '{"tool": NaN}',
        '{"tool": Infinity}',
        '{"tool": -Infinity}',
        '{"tool": 1e400}',
        '{"tool": ' + str(10**400) + "}",
    ],
)
def test_put_session_with_a_non_finite_or_huge_number_is_422(client, body):
    before = client.get("/api/session").json()
    answer = client.put("/api/session", content=body, headers=JSON)
    assert answer.status_code == 422, answer.text
    assert client.get("/api/session").json() == before


@pytest.mark.parametrize("password", ["Infinity", "NaN", "-Infinity", str(10**400)])
def test_a_login_password_that_is_not_a_string_is_422(client, password):
    body = '{"name": "admin", "password": ' + password + "}"
    answer = client.post("/api/login", content=body, headers=JSON)
    assert answer.status_code == 422, answer.text


def _put(client, document: dict):
    return client.put(f"/api/preferences/admin/{TOOL}", content=json.dumps(document), headers=JSON)


def test_a_huge_integer_as_a_parameter_is_422_and_changes_nothing(client):
    document = memory_document("admin", TOOL, _network(5))
    document["network"]["params"]["kappa"] = 10**400
    document["parameters"]["kappa"] = 10**400
    answer = _put(client, document)
    assert answer.status_code == 422 and "kappa" in answer.text
    assert client.get(f"/api/preferences/admin/{TOOL}").status_code == 404


@pytest.mark.parametrize("where", ["weights", "centres", "n_seen", "bias"])
def test_a_huge_integer_in_the_network_is_422(client, where):
    document = memory_document("admin", TOOL, _network(5))
    learned = document["network"]["state"]
    if where == "centres":
        learned["centres"][0][0] = 10**400
    elif where == "weights":
        learned["weights"][0] = 10**400
    else:
        learned[where] = 10**400
    answer = _put(client, document)
    assert answer.status_code == 422, answer.text
    assert client.get(f"/api/preferences/admin/{TOOL}").status_code == 404


@pytest.mark.parametrize(("name", "value"), [("window", 10**9), ("n_active", 10**6), ("max_units", 10**12)])
def test_parameters_beyond_their_bounds_are_422(client, name, value):
    document = memory_document("admin", TOOL, _network(5))
    document["network"]["params"][name] = value
    answer = _put(client, document)
    assert answer.status_code == 422 and name in answer.text


def test_an_import_above_the_unit_cap_is_422_and_changes_nothing(client):
    answer = _put(client, memory_document("admin", TOOL, _network(CAP + 1)))
    assert answer.status_code == 422 and f"at most {CAP}" in answer.text
    assert client.get(f"/api/preferences/admin/{TOOL}").status_code == 404


def test_the_largest_allowed_memory_imports_and_its_export_imports_back(client):
    assert _put(client, memory_document("admin", TOOL, _network(CAP))).status_code == 200
    exported = client.get(f"/api/preferences/admin/{TOOL}").json()
    assert exported["units"] == CAP
    assert exported["network"]["params"]["max_units"] == CAP, "it will not grow past the cap"
    assert _put(client, exported).status_code == 200
    state = client.get("/api/state").json()
    assert state["memory"]["max_units"] == CAP and state["memory"]["full"] is True


def test_the_default_cap_is_2000(tmp_path):
    assert Settings(data_dir=tmp_path).max_memory_units == 2000
