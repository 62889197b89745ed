"""The wheel: built from the repository, installed into a fresh venv with no source tree on the
path, and run from an empty folder as a user would (``learning-camera serve``, ``db upgrade``).

The fresh venv gets the wheel alone (``pip install --no-deps``); its dependencies come from this
test environment's site-packages through a ``.pth`` file (see ``_lend_dependencies``), so that
nothing is downloaded again.
"""

from __future__ import annotations

import compileall
import json
import os
import shutil
import sqlite3
import subprocess
import sys
import sysconfig
import time
import tomllib
import venv
import zipfile
from collections.abc import Iterator
from dataclasses import dataclass
from importlib.metadata import distributions
from pathlib import Path

import httpx
import pytest
from alembic.script import ScriptDirectory
from support.served_app import free_port

from app import __version__

REPOSITORY = Path(__file__).resolve().parents[1]
#: The repository's top-level folder → where the wheel carries it.
BUNDLED = {"static": "app/static", "robots": "app/robots", "alembic": "app/migrations"}
ADMIN_PASSWORD = "packaging-test-admin"
START_TIMEOUT_S = 120.0  # a cold start on a loaded 2-core machine (imports, pinocchio, viser)

pytestmark = pytest.mark.slow


@dataclass(frozen=True)
class FreshVenv:
    """A venv holding only the wheel (its dependencies lent from the test environment)."""

    root: Path
    site_packages: Path

    @property
    def python(self) -> Path:
        """The venv's interpreter."""
        return self.root / "bin" / "python"

    @property
    def command(self) -> Path:
        """The ``learning-camera`` console script the wheel installed."""
        return self.root / "bin" / "learning-camera"


def _user_environment(**extra: str) -> dict[str, str]:
    """This process's environment without anything pointing into the source tree or
    configuring the service (``PYTHONPATH``, ``LCP_*``), plus ``extra``."""
    environment = {k: v for k, v in os.environ.items() if k != "PYTHONPATH" and not k.startswith("LCP_")}
    return {**environment, **extra}


def _files_under(folder: Path) -> dict[str, bytes]:
    """The files below ``folder`` (relative POSIX path → content), bytecode caches left out."""
    return {
        path.relative_to(folder).as_posix(): path.read_bytes()
        for path in sorted(folder.rglob("*"))
        if path.is_file() and "__pycache__" not in path.parts
    }


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """The wheel, built by pip (isolated build, as ``pip install .`` does) from a copy of the
    repository that also holds what a developer's checkout has besides the sources."""
    source = tmp_path_factory.mktemp("checkout") / "learning-camera"
    shutil.copytree(
        REPOSITORY,
        source,
        ignore=shutil.ignore_patterns(
            ".git",
            ".venv",
            "build",
            "dist",
            "*.egg-info",
            "__pycache__",
            ".pytest_cache",
            ".ruff_cache",
            "data",
            "results",
        ),
    )
    for folder in BUNDLED:  # bytecode of the migrations and the URDF generator, as after a run
        compileall.compile_dir(source / folder, quiet=1)
    (source / "data").mkdir()
    (source / "data" / "learning-camera.sqlite3").write_bytes(b"a developer's database")
    (source / ".venv").mkdir()
    (source / ".venv" / "pyvenv.cfg").write_text("home = /usr/bin\n")
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--wheel-dir", str(out), str(source)],
        check=True,
        env=_user_environment(),
    )
    (built,) = out.glob("learning_camera-*.whl")
    return built


def _lend_dependencies(site_packages: Path) -> None:
    """Put this test environment's site-packages on the fresh venv's path.

    One ``.pth`` file: the folders (``.pth`` lines are only appended to ``sys.path``; the
    ``.pth`` files inside them are not read), then the lines of those ``.pth`` files that set up
    a dependency (cmeel's puts pinocchio's prefix on the path), except those of this project's
    own installation (the editable install's finder would import ``app`` from the checkout).
    """
    folders = list(dict.fromkeys([sysconfig.get_path("purelib"), sysconfig.get_path("platlib")]))
    own = {
        file.name
        for installed in distributions(path=folders)
        if installed.metadata["Name"] == "learning-camera"
        for file in installed.files or ()
        if file.name.endswith(".pth")
    }
    lines = list(folders)
    for folder in folders:
        for pth in sorted(Path(folder).glob("*.pth")):
            if pth.name in own:
                continue
            for line in pth.read_text().splitlines():
                if line.startswith(("import ", "import\t")):
                    lines.append(line)
                elif line.strip() and not line.startswith("#"):
                    lines.append(str(Path(folder, line.strip()).resolve()))
    (site_packages / "00-test-environment.pth").write_text("\n".join(lines) + "\n")


@pytest.fixture(scope="module")
def fresh_venv(wheel: Path, tmp_path_factory) -> FreshVenv:
    """A new venv with the wheel installed (``pip install --no-deps``), nothing else of ours."""
    root = tmp_path_factory.mktemp("venv") / "fresh"
    venv.create(root, with_pip=False)
    python = root / "bin" / "python"
    site_packages = Path(
        subprocess.run(
            [str(python), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
            check=True,
            capture_output=True,
            text=True,
        ).stdout.strip()
    )
    subprocess.run(
        [sys.executable, "-m", "pip", "--python", str(python), "install", "--quiet", "--no-deps", str(wheel)],
        check=True,
        env=_user_environment(),
    )
    _lend_dependencies(site_packages)
    return FreshVenv(root, site_packages)


@pytest.fixture
def empty_folder(tmp_path) -> Path:
    """An empty working directory, far from the source tree."""
    folder = tmp_path / "empty"
    folder.mkdir()
    return folder


def test_the_wheel_holds_the_package_and_its_files_and_nothing_else(wheel: Path) -> None:
    with zipfile.ZipFile(wheel) as archive:
        names = archive.namelist()
        tops = {name.split("/", 1)[0] for name in names}
        assert tops == {"app", f"learning_camera-{__version__}.dist-info"}  # no tests/, data/, .venv/
        assert not [name for name in names if "__pycache__" in name or name.endswith(".pyc")]
        for folder, inside in BUNDLED.items():
            expected = _files_under(REPOSITORY / folder)
            assert expected, folder
            for relative, content in expected.items():
                assert archive.read(f"{inside}/{relative}") == content, f"{folder}/{relative}"
    sources = {
        path.relative_to(REPOSITORY).as_posix()
        for path in (REPOSITORY / "app").rglob("*.py")
        if "__pycache__" not in path.parts
    }
    assert sources <= set(names)


def test_the_installed_app_comes_from_the_fresh_venv(fresh_venv: FreshVenv, empty_folder: Path) -> None:
    probe = (
        "import json, sys\n"
        "import app, app.resources as r, pinocchio\n"
        "print(json.dumps({'app': app.__file__, 'static': str(r.STATIC_DIR),\n"
        "    'robots': str(r.ROBOTS_DIR), 'migrations': str(r.MIGRATIONS_DIR),\n"
        "    'path': sys.path, 'finders': [repr(f) for f in sys.meta_path]}))\n"
    )
    answer = subprocess.run(
        [str(fresh_venv.python), "-c", probe],
        cwd=empty_folder,
        check=True,
        capture_output=True,
        text=True,
        env=_user_environment(),
    )
    found = json.loads(answer.stdout)
    package = fresh_venv.site_packages / "app"
    assert Path(found["app"]) == package / "__init__.py"
    assert Path(found["static"]) == package / "static"
    assert Path(found["robots"]) == package / "robots"
    assert Path(found["migrations"]) == package / "migrations"
    # No other entry of the path offers an ``app`` package, and no editable finder is installed.
    others = [
        entry
        for entry in found["path"]
        if entry and Path(entry) != fresh_venv.site_packages and Path(entry, "app", "__init__.py").exists()
    ]
    assert others == []
    assert str(REPOSITORY) not in found["path"]
    assert not [finder for finder in found["finders"] if "editable" in finder]


@pytest.fixture
def served(fresh_venv: FreshVenv, empty_folder: Path) -> Iterator[str]:
    """``learning-camera serve`` of the fresh venv, started in an empty folder; its base URL."""
    port = free_port()
    log_path = empty_folder.parent / "serve.log"
    with open(log_path, "w") as log:
        process = subprocess.Popen(
            [str(fresh_venv.command), "serve", "--host", "127.0.0.1", "--port", str(port)],
            cwd=empty_folder,
            stdout=log,
            stderr=subprocess.STDOUT,
            env=_user_environment(LCP_ADMIN_PASSWORD=ADMIN_PASSWORD),
        )
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + START_TIMEOUT_S
        while True:
            if process.poll() is not None:
                pytest.fail(f"learning-camera serve exited:\n{log_path.read_text()}")
            try:
                if httpx.get(base + "/api/health", timeout=2).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            if time.monotonic() > deadline:
                pytest.fail(f"no answer within {START_TIMEOUT_S:.0f} s:\n{log_path.read_text()}")
            time.sleep(0.2)
        yield base
    finally:
        process.terminate()
        try:
            process.wait(timeout=15)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


def test_serve_from_an_empty_folder_gives_the_console_health_and_a_login(
    served: str, empty_folder: Path
) -> None:
    with httpx.Client(base_url=served, timeout=10) as client:
        page = client.get("/")
        assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
        assert page.content == (REPOSITORY / "static" / "index.html").read_bytes()
        script = client.get("/static/console.js")
        assert script.status_code == 200
        assert script.content == (REPOSITORY / "static" / "console.js").read_bytes()
        assert client.get("/static/no-such-file.js").status_code == 404

        health = client.get("/api/health")
        assert health.status_code == 200 and health.json()["status"] == "ok"

        assert client.post("/api/login", json={"name": "admin", "password": "wrong"}).status_code == 401
        login = client.post("/api/login", json={"name": "admin", "password": ADMIN_PASSWORD})
        assert login.status_code == 200 and login.json()["operator"] == "admin"
        tools = client.get("/api/tools", headers={"Authorization": f"Bearer {login.json()['token']}"})
        assert tools.status_code == 200
    # The tools come from the packaged cell.toml; the database was made in ./data of the folder.
    cell = tomllib.loads((REPOSITORY / "robots" / "cell.toml").read_text())
    assert {tool["name"] for tool in tools.json()} == {tool["name"] for tool in cell["tools"]}
    assert (empty_folder / "data" / "learning-camera.sqlite3").is_file()
    # What the start printed tells the user where to go and how to log in, and no other
    # address (the 3D scene's own loopback server is reached through /scene/).
    printed = (empty_folder.parent / "serve.log").read_text()
    assert f"console on {served}/" in printed
    assert "account 'admin' was created with the password of LCP_ADMIN_PASSWORD" in printed
    assert "viser" not in printed and "Websocket" not in printed, printed


def test_db_upgrade_from_an_empty_folder_migrates_to_head(fresh_venv: FreshVenv, empty_folder: Path) -> None:
    answer = subprocess.run(
        [str(fresh_venv.command), "db", "upgrade"],
        cwd=empty_folder,
        capture_output=True,
        text=True,
        env=_user_environment(),
    )
    assert answer.returncode == 0, answer.stdout + answer.stderr
    database = empty_folder / "data" / "learning-camera.sqlite3"
    with sqlite3.connect(database) as connection:
        (version,) = connection.execute("select version_num from alembic_version").fetchone()
    assert version == ScriptDirectory(str(REPOSITORY / "alembic")).get_current_head()
