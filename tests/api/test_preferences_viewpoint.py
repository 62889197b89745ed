"""Memory documents with the viewpoint networks (version 2), and version 1 exports."""

from __future__ import annotations

import copy
import json
import math
import time

import numpy as np
import pytest
from support.app_client import app_client
from support.auth_helpers import TOOL, login, memory_document, network_with_units

from app.api.messages import MEMORY_FORMAT
from app.learning import MRAN
from app.learning.preference_networks import PreferenceNetworks


def wait_until(condition, timeout: float) -> bool:
    """Whether ``condition()`` holds within ``timeout`` [s] (polled)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if condition():
            return True
        time.sleep(0.02)
    return condition()


PLACES = [[1.95, 0.3, 1.0], [1.9, -0.35, 0.8], [2.0, 0.0, 1.2]]  # [m]


def _app(tmp_path, name="a"):
    return app_client(tmp_path / name)


@pytest.fixture
def client(tmp_path):
    with _app(tmp_path) as test_client:
        login(test_client)
        yield test_client


def _networks() -> PreferenceNetworks:
    nets = PreferenceNetworks(network_with_units(12))
    for _ in range(6):
        nets.learn_error(PLACES[0], None, azimuth=0.02, elevation=-0.02)
        nets.learn_error(PLACES[1], None, azimuth=-0.02)
    return nets


def _document(nets: PreferenceNetworks) -> dict:
    state = nets.to_state()
    return {
        "format": MEMORY_FORMAT,
        "version": 2,
        "operator": "admin",
        "tool": TOOL,
        "revision": 1,
        "units": nets.n_units,
        "parameters": nets.zoom.params(),
        "network": state,
    }


def test_a_version_2_memory_round_trips_into_the_live_memory_and_a_fresh_database(client, tmp_path):
    service = client.app.state.service
    here = service.control.state().snapshot.report.position.tolist()  # the tool at rest
    nets = _networks()
    for _ in range(6):
        nets.learn_error(here, None, azimuth=-0.02, elevation=0.02)
    answer = client.put(f"/api/preferences/admin/{TOOL}", json=_document(nets))
    assert answer.status_code == 200 and answer.json()["units"] == nets.n_units
    report = service.control.state().snapshot.report  # the import answers once the loop uses it
    assert report.learned_offset == nets.predict_one(report.position)
    expected = nets.predict_viewpoint(here)
    assert expected[0] < -0.03 and expected[1] > 0.03
    used = wait_until(lambda: service.control.state().snapshot.report.view_learned == expected, 5.0)
    assert used, "the running loop uses the imported viewpoint"
    exported = client.get(f"/api/preferences/admin/{TOOL}").json()
    assert exported["version"] == 2 and exported["network"]["version"] == 2
    stored = PreferenceNetworks.from_state(exported["network"])
    for p in [*PLACES, here]:
        assert stored.predict_viewpoint(p) == nets.predict_viewpoint(p)
        assert stored.predict_one(p) == nets.predict_one(p)
    with _app(tmp_path, "fresh") as other:
        login(other)
        assert other.put(f"/api/preferences/admin/{TOOL}", json=exported).status_code == 200
        again = other.get(f"/api/preferences/admin/{TOOL}").json()
        assert again["network"] == exported["network"]


def test_an_old_version_1_export_still_imports_and_exports_as_version_1(client):
    net = network_with_units(20)
    old = memory_document("admin", TOOL, net)
    assert old["version"] == 1 and old["network"]["format"] == "mran"
    assert client.put(f"/api/preferences/admin/{TOOL}", json=old).status_code == 200
    service = client.app.state.service
    report = service.control.state().snapshot.report
    assert report.learned_offset == net.predict_one(report.position)
    assert report.view_learned == (0.0, 0.0)
    exported = client.get(f"/api/preferences/admin/{TOOL}").json()
    assert exported["version"] == 1 and MRAN.from_state(exported["network"]).n_units == 20


def _nan_in_azimuth(document: dict) -> None:
    document["network"]["viewpoint"]["azimuth"]["state"]["weights"][0] = math.nan


@pytest.mark.parametrize(
    "damage",
    [
        lambda d: d.update(version=1),  # a version 1 document cannot hold viewpoint networks
        lambda d: d.update(version=3),
        lambda d: d["network"].update(version=3),
        lambda d: d["network"]["viewpoint"].pop("elevation"),
        lambda d: d["network"]["viewpoint"].update(azimuth={"hello": "world"}),
        lambda d: d["network"]["viewpoint"]["azimuth"]["params"].update(n_inputs=2),
        lambda d: d["network"]["viewpoint"]["azimuth"]["state"]["widths"].__setitem__(0, [1e-300] * 3),
        lambda d: d["network"]["zoom"]["state"]["widths"].__setitem__(0, [1e-300] * 3),
    ],
)
def test_a_bad_version_2_document_is_refused_and_changes_nothing(client, damage):
    first = _networks()
    assert client.put(f"/api/preferences/admin/{TOOL}", json=_document(first)).status_code == 200
    before = client.get(f"/api/preferences/admin/{TOOL}").json()
    document = copy.deepcopy(_document(_networks()))
    document["network"]["viewpoint"]["azimuth"]["state"]["weights"][0] += 1.0  # a different one
    damage(document)
    answer = client.put(f"/api/preferences/admin/{TOOL}", json=document)
    assert answer.status_code == 422 and answer.json()["detail"]
    after = client.get(f"/api/preferences/admin/{TOOL}").json()
    assert after["revision"] == before["revision"] and after["network"] == before["network"]


def test_a_non_finite_viewpoint_weight_is_refused(client):
    document = _document(_networks())
    text = _json_with_nan(document)
    answer = client.put(
        f"/api/preferences/admin/{TOOL}", content=text, headers={"content-type": "application/json"}
    )
    assert answer.status_code == 422
    assert client.get(f"/api/preferences/admin/{TOOL}").status_code == 404


def _json_with_nan(document: dict) -> str:
    _nan_in_azimuth(document)
    return json.dumps(document)  # NaN, as a careless exporter writes it


def test_the_viewpoint_networks_are_bounded_as_the_zoom_network(client):
    nets = _networks()
    rng = np.random.default_rng(3)
    while nets.azimuth.n_units <= client.app.state.service.settings.max_memory_units:
        x = rng.uniform([1.8, -0.55, 0.6], [2.05, 0.55, 1.45])
        nets.azimuth._add_units(x[None], np.full((1, 3), 0.05), np.array([0.1]))
    answer = client.put(f"/api/preferences/admin/{TOOL}", json=_document(nets))
    assert answer.status_code == 422 and "units" in answer.json()["detail"]
