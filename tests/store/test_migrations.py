"""Alembic migrations on SQLite and on a real PostgreSQL: empty → head, and down and up
again on a seeded database."""

from __future__ import annotations

from datetime import UTC, datetime

import sqlalchemy as sa
from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext

from app.store.database import downgrade, make_engine, upgrade
from app.store.models import Base
from app.store.repository import CorrectionRecord, MemoryRecord, Repository


def test_upgrade_from_empty_to_head_matches_the_models(url):
    upgrade(url)
    engine = make_engine(url)
    with engine.connect() as connection:
        assert compare_metadata(MigrationContext.configure(connection), Base.metadata) == []
        version = connection.execute(sa.text("select version_num from alembic_version")).scalar()
        if engine.dialect.name == "sqlite":
            assert connection.execute(sa.text("PRAGMA journal_mode")).scalar() == "wal"
    engine.dispose()
    assert version == "0005_population"


def test_down_to_nothing_and_up_again(url):
    upgrade(url)
    downgrade(url, "base")
    engine = make_engine(url)
    with engine.connect() as connection:
        assert set(sa.inspect(connection).get_table_names()) == {"alembic_version"}
    engine.dispose()
    upgrade(url)
    engine = make_engine(url)
    with engine.connect() as connection:
        assert compare_metadata(MigrationContext.configure(connection), Base.metadata) == []
    engine.dispose()


def _seed(repository: Repository) -> None:
    repository.create_operator("bob", "hash", "operator")
    repository.sync_tools([("gripper", "Gripper")])
    state = {"format": "mran", "version": 1, "params": {"kappa": 0.1}, "state": {"x": [1, 2]}}
    repository.save_memory(
        MemoryRecord("bob", "gripper", 3, 2, state["params"], state, "paper", datetime.now(UTC)),
        [CorrectionRecord(datetime.now(UTC), "bob", "gripper", (1.0, 2.0, 3.0), -1.0, -0.02, 3)],
    )


def test_downgrade_and_upgrade_again_keep_the_data(url):
    upgrade(url)
    seeding = make_engine(url)
    _seed(Repository(seeding))
    seeding.dispose()
    downgrade(url, "0001")
    engine = make_engine(url)
    with engine.connect() as connection:
        columns = {c["name"] for c in sa.inspect(connection).get_columns("memories")}
    assert "preset" not in columns
    engine.dispose()
    upgrade(url)
    engine = make_engine(url)
    repository = Repository(engine)
    memory = repository.memory("bob", "gripper")
    assert memory is not None and memory.revision == 3 and memory.state["state"] == {"x": [1, 2]}
    assert memory.preset is None, "the column came back empty, the row survived"
    total, rows = repository.corrections(operator="bob", offset=0, limit=10)
    assert total == 1 and rows[0]["position"] == [1.0, 2.0, 3.0]
    assert [o.name for o in repository.operators()] == ["bob"]
    engine.dispose()


def test_db_upgrade_command(tmp_path, monkeypatch, capsys):
    from app.cli import main

    monkeypatch.setenv("LCP_DATA_DIR", str(tmp_path))
    assert main(["db", "upgrade"]) == 0
    assert "head" in capsys.readouterr().out
    assert (tmp_path / "learning-camera.sqlite3").exists()
