"""The repository's ``alembic.ini``: a developer's ``alembic`` commands act on the service's
database (``LCP_DATABASE_URL``, else the SQLite file in ``LCP_DATA_DIR``)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import sqlalchemy as sa
from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext
from alembic.script import ScriptDirectory

from app.resources import MIGRATIONS_DIR
from app.settings import Settings
from app.store.database import make_engine, sqlite_url
from app.store.models import Base

ALEMBIC_INI = Path(__file__).resolve().parents[2] / "alembic.ini"


def _alembic(*arguments: str, cwd: Path, **env: str) -> subprocess.CompletedProcess:
    environment = {k: v for k, v in os.environ.items() if not k.startswith("LCP_")} | env
    return subprocess.run(
        [sys.executable, "-m", "alembic", "-c", str(ALEMBIC_INI), *arguments],
        cwd=cwd,
        env=environment,
        capture_output=True,
        text=True,
    )


def _at_head(url: str) -> None:
    with make_engine(url).connect() as connection:
        version = connection.execute(sa.text("select version_num from alembic_version")).scalar()
        assert compare_metadata(MigrationContext.configure(connection), Base.metadata) == []
    assert version == ScriptDirectory(str(MIGRATIONS_DIR)).get_current_head()


def test_upgrade_head_migrates_the_sqlite_file_of_the_data_dir(tmp_path):
    data_dir = tmp_path / "data"  # not there yet: made as the service makes it
    answer = _alembic("upgrade", "head", cwd=tmp_path, LCP_DATA_DIR=str(data_dir))
    assert answer.returncode == 0, answer.stderr
    _at_head(Settings(data_dir=data_dir).resolved_database_url)


def test_upgrade_and_downgrade_follow_the_database_url(tmp_path):
    url = sqlite_url(tmp_path / "chosen.sqlite3")
    assert _alembic("upgrade", "head", cwd=tmp_path, LCP_DATABASE_URL=url).returncode == 0
    _at_head(url)
    assert not (tmp_path / "data").exists()  # the default file was left alone
    assert _alembic("downgrade", "base", cwd=tmp_path, LCP_DATABASE_URL=url).returncode == 0
    with make_engine(url).connect() as connection:
        assert sa.inspect(connection).get_table_names() == ["alembic_version"]
