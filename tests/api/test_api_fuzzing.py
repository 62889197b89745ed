"""Property-based fuzzing of the OpenAPI schema (schemathesis): no request gets a 5xx."""

from __future__ import annotations

import json

import pytest
import schemathesis
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from support.auth_helpers import ADMIN_PASSWORD, login

from app.main import create_app
from app.settings import Settings


@pytest.fixture(scope="module")
def running_app(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fuzz")
    app = create_app(Settings(data_dir=folder, admin_password=ADMIN_PASSWORD))
    with TestClient(app) as client:  # runs the lifespan: the service is up
        token = login(client)
        app.state.fuzz_token = token
        yield app


@pytest.fixture(scope="module")
def api_schema(running_app):
    return schemathesis.openapi.from_asgi("/openapi.json", running_app)


schema = schemathesis.pytest.from_fixture("api_schema")


@pytest.mark.slow
@schema.parametrize()
@settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck))
def test_no_request_gets_a_server_error(case, running_app):
    headers = {"Authorization": f"Bearer {running_app.state.fuzz_token}"}
    if case.path == "/api/logout":
        return  # would end the session the other cases use
    response = case.call(headers=headers)
    assert response.status_code < 500, f"{case.method} {case.path}: {response.text[:300]}"


#: Routes that answered 500 to numbers JSON has no words for (issue 16): NaN and infinity
#: (Python's JSON parser takes them), 1e400 and an integer of 401 digits.
ROUTES_THAT_GAVE_500 = [
    ("/api/session", "PUT"),
    ("/api/login", "POST"),
    ("/api/preferences/{operator}/{tool}", "PUT"),
    ("/api/operators", "POST"),
]
NUMBERS_JSON_CANNOT_SAY = ["NaN", "Infinity", "-Infinity", "1e400", "-1e400", str(10**400), str(-(10**400))]
_SPLICE = "__spliced_number__"


def _leaves(value, path=()):
    """Paths to every value inside a JSON body (objects and arrays), the body itself first."""
    yield path
    if isinstance(value, dict):
        for key, item in value.items():
            yield from _leaves(item, (*path, key))
    elif isinstance(value, list):
        for index, item in enumerate(value):
            yield from _leaves(item, (*path, index))


def _spliced(body, path, number: str) -> str:
    """``body`` as JSON text with the value at ``path`` replaced by the raw ``number``."""
    if not path:
        return number
    body = json.loads(json.dumps(body))
    target = body
    for step in path[:-1]:
        target = target[step]
    target[path[-1]] = _SPLICE
    return json.dumps(body).replace(f'"{_SPLICE}"', number)


@pytest.mark.slow
@pytest.mark.parametrize(("path", "method"), ROUTES_THAT_GAVE_500)
def test_no_number_json_cannot_say_gets_a_server_error(api_schema, running_app, path, method):
    strategy = api_schema[path][method].as_strategy()
    client = TestClient(running_app)  # the module's service is already running
    headers = {"Authorization": f"Bearer {running_app.state.fuzz_token}", "content-type": "application/json"}

    @given(case=strategy, data=st.data())
    @settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck))
    def check(case, data) -> None:
        body = case.body if isinstance(case.body, (dict, list)) else {}
        where = data.draw(st.sampled_from(list(_leaves(body))))
        number = data.draw(st.sampled_from(NUMBERS_JSON_CANNOT_SAY))
        text = _spliced(body, where, number)
        response = client.request(method, case.formatted_path, content=text, headers=headers)
        assert response.status_code < 500, (
            f"{method} {case.formatted_path} {text[:200]}: {response.text[:300]}"
        )
        assert response.status_code not in (200, 201), "a number out of range was accepted"

    check()
