"""A new operator starts from what another taught, on a real server over the websocket:
one operator teaches a tool at three places; the population is rebuilt in the background;
a second operator, new, takes control with that tool and finds the first one's zoom at
each place without a correction, and the state says where the memory came from."""

from __future__ import annotations

import time

import httpx
import numpy as np
import pytest
from support.console_socket import ConsoleSocket
from support.operator_moves import arm, drive_to, teach
from support.served_app import start_server

pytestmark = pytest.mark.slow

#: [m] three places of the work volume, 0.59-0.75 m apart (their units do not mix)
PLACES = [np.array([2.02, -0.30, 0.80]), np.array([1.87, 0.15, 1.25]), np.array([1.95, 0.45, 0.75])]
PUSHES = [-1.0, 1.0, -1.0]  # the zoom axis at each: closer, farther, closer


def _auth(token: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {token}"}


def test_a_new_operator_arrives_at_the_places_another_taught_with_their_zoom(tmp_path):
    server = start_server(tmp_path / "data", LCP_POPULATION_REBUILD_S="1")
    try:
        admin = _auth(server.login())
        created = httpx.post(
            server.http + "/api/operators", json={"name": "bob", "password": "bobs-password"}, headers=admin
        )
        assert created.status_code == 201
        teacher = ConsoleSocket(server.ws, token=server.login())
        try:
            teacher.wait_for(lambda s: s["controller"])
            arm(teacher)
            taught = [
                teach(teacher, place, zoom, seconds=1.2, rearm="starved", timeout=30.0)
                for place, zoom in zip(PLACES, PUSHES, strict=True)
            ]
            assert teacher.state["memory"].get("origin") is None, "the first operator started empty"
        finally:
            teacher.close()
        revision = _population_with_operators(server, admin, 1)

        newcomer = ConsoleSocket(server.ws, token=server.login("bob", "bobs-password"))
        try:
            started = newcomer.wait_for(
                lambda s: (
                    s["controller"] and s["operator"] == "bob" and s["memory"].get("origin") is not None
                ),
                timeout=15,
            )
            assert started["memory"]["origin"] == {"population": revision, "operators": 1}
            assert started["memory"]["units"] >= 3 and started["memory"]["revision"] == 1
            arm(newcomer)
            for place, lesson in zip(PLACES, taught, strict=True):
                arrived = drive_to(newcomer, place, 30.0, rearm="starved")
                offset = arrived["zoom"]["learned_offset"]
                assert offset == pytest.approx(lesson.offset, abs=0.15 * abs(lesson.offset)), (
                    f"at {place}: the newcomer's zoom offset {offset:+.3f} m, taught {lesson.offset:+.3f} m"
                )
            assert newcomer.state["memory"]["revision"] == 1, "no correction was needed (nor learned)"
        finally:
            newcomer.close()
        exported = httpx.get(server.http + "/api/preferences/bob/laser_vibrometer", headers=admin).json()
        assert exported["origin"] == {"population": revision, "operators": 1}
    finally:
        server.stop()


def _population_with_operators(server, headers: dict[str, str], operators: int, timeout: float = 20.0) -> int:
    """The revision of the tool's population once the builder fitted it to ``operators``
    memories at their newest revision."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        listed = httpx.get(server.http + "/api/populations", headers=headers).json()
        preferences = httpx.get(server.http + "/api/preferences", headers=headers).json()
        stored = {p["operator"]: p["revision"] for p in preferences if p["tool"] == "laser_vibrometer"}
        for population in listed:
            if population["tool"] == "laser_vibrometer" and population["operators"] == operators:
                exported = httpx.get(
                    server.http + "/api/populations/laser_vibrometer", headers=headers
                ).json()
                if exported["revision"] == population["revision"] and stored:
                    return int(population["revision"])
        time.sleep(0.2)
    raise AssertionError(f"no population of {operators} operators within {timeout} s")
