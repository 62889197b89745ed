"""Where the package's files are found in a checkout (the wheel's side: test_packaging.py)."""

from __future__ import annotations

import tomllib
from pathlib import Path

from app import resources

REPOSITORY = Path(__file__).resolve().parents[1]


def test_a_checkout_uses_its_own_top_level_folders() -> None:
    # An edit to static/, robots/ or alembic/ takes effect without a reinstall.
    assert resources.STATIC_DIR == REPOSITORY / "static"
    assert resources.ROBOTS_DIR == REPOSITORY / "robots"
    assert resources.MIGRATIONS_DIR == REPOSITORY / "alembic"


def test_the_folders_hold_what_the_service_reads() -> None:
    assert (resources.STATIC_DIR / "index.html").is_file()
    cell = tomllib.loads(resources.CELL_FILE.read_text())
    for robot in ("floor_robot", "gantry_robot", "structure"):
        assert (resources.ROBOTS_DIR / cell[robot]["urdf"]).is_file(), robot
    assert (resources.MIGRATIONS_DIR / "env.py").is_file()
    assert (resources.MIGRATIONS_DIR / "script.py.mako").is_file()
    assert list((resources.MIGRATIONS_DIR / "versions").glob("*.py"))
