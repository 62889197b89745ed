"""Property-based fuzzing of the OpenAPI schema (schemathesis): no request gets a 5xx."""

from __future__ import annotations

import pytest
import schemathesis
from auth_helpers import ADMIN_PASSWORD, login
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, settings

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
