"""One rule for operator names, in the API and the command line; a stored row with a bad
name (from before the rule) never stops the service."""

from __future__ import annotations

from datetime import UTC, datetime

import pytest
import sqlalchemy as sa
from fastapi.testclient import TestClient

from app.cli import main
from app.main import create_app
from app.settings import Settings
from app.store.database import make_engine, sqlite_url, upgrade

PASSWORD = "test-admin-password"
BAD_NAMES = [
    "",
    "admin\u200b",
    "\u202eadmin",
    "a/b",
    "x" * 300,
    "x" * 65,
    "admin\n",
    "..",
    ".",
    "-x",
    "adm in",
    "ädmin",
]
GOOD_NAMES = ["bob", "a", "x" * 64, "ada.lovelace", "op_7-b", "7"]


@pytest.mark.parametrize("name", BAD_NAMES)
def test_the_cli_refuses_what_the_api_refuses(tmp_path, monkeypatch, capsys, name):
    monkeypatch.setenv("LCP_DATA_DIR", str(tmp_path))
    monkeypatch.setenv("LCP_NEW_PASSWORD", "a-long-password")
    assert main(["operators", "add", "--", name]) == 1
    assert "invalid operator name" in capsys.readouterr().out
    assert main(["operators", "list"]) == 0
    assert capsys.readouterr().out == "", "nothing was added"


@pytest.mark.parametrize("name", BAD_NAMES)
def test_the_shared_rule_refuses_the_bad_names(name):
    from app.accounts.operator_names import check_operator_name, is_operator_name

    with pytest.raises(ValueError, match="invalid operator name"):
        check_operator_name(name)
    assert is_operator_name(name) is False


@pytest.mark.parametrize("name", GOOD_NAMES)
def test_the_cli_accepts_what_the_api_accepts(tmp_path, monkeypatch, name):
    monkeypatch.setenv("LCP_DATA_DIR", str(tmp_path))
    monkeypatch.setenv("LCP_NEW_PASSWORD", "a-long-password")
    assert main(["operators", "add", name]) == 0
    assert main(["operators", "remove", name]) == 0


def test_the_api_uses_the_same_rule(tmp_path):
    with TestClient(create_app(Settings(data_dir=tmp_path, admin_password=PASSWORD))) as client:
        headers = {
            "Authorization": "Bearer "
            + client.post("/api/login", json={"name": "admin", "password": PASSWORD}).json()["token"]
        }
        for name in BAD_NAMES:
            answer = client.post(
                "/api/operators", headers=headers, json={"name": name, "password": "a-long-password"}
            )
            assert answer.status_code == 422, name
        for name in GOOD_NAMES:
            answer = client.post(
                "/api/operators", headers=headers, json={"name": name, "password": "a-long-password"}
            )
            assert answer.status_code == 201, (name, answer.text)


def test_a_bad_stored_name_does_not_stop_the_service(tmp_path, monkeypatch):
    """An empty name sorted first and the loop refused to start on it."""
    url = sqlite_url(tmp_path / "learning-camera.sqlite3")
    upgrade(url)
    engine = make_engine(url)
    with engine.begin() as connection:
        for name in ("", "zed"):
            connection.execute(
                sa.text(
                    "INSERT INTO operators (name, password_hash, role, created_at) "
                    "VALUES (:name, 'hash', 'operator', :now)"
                ),
                {"name": name, "now": datetime.now(UTC)},
            )
    engine.dispose()
    with TestClient(create_app(Settings(data_dir=tmp_path))) as client:
        assert client.get("/api/health").json()["loop_running"] is True
        assert client.app.state.service.control.operator == "zed"
    monkeypatch.setenv("LCP_DATA_DIR", str(tmp_path))
    assert main(["operators", "remove", ""]) == 0, "the bad row can be removed"
