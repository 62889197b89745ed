"""Where the service's own files are: the console page, the cell's robot files, the migrations.

An installed wheel carries them inside the ``app`` package (``app/static``, ``app/robots``,
``app/migrations``: ``setup.py`` maps the repository's top-level folders there at build time).
A checkout, and an editable install (which runs the checkout's code), has them in those
top-level folders, ``static/``, ``robots/`` and ``alembic/``, next to ``app/``. Both are found
from the ``app`` package's files (``importlib.resources``), never from the working directory.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path


def _app_package() -> Path:
    """The folder of the ``app`` package (a wheel's, or the checkout's ``app/``)."""
    package = files("app")
    if not isinstance(package, Path):  # a zip import: pinocchio and StaticFiles need real files
        raise RuntimeError(f"learning-camera must be installed as files, not imported from {package}")
    return package


def _folder(in_wheel: str, in_checkout: str) -> Path:
    """``app/<in_wheel>`` of an installed wheel, else the checkout's ``<in_checkout>/``."""
    package = _app_package()
    bundled = package / in_wheel
    return bundled if bundled.is_dir() else package.parent / in_checkout


#: The console page: index.html and its CSS and JavaScript modules.
STATIC_DIR = _folder("static", "static")
#: The URDFs of the robots and the process structure, and the cell description.
ROBOTS_DIR = _folder("robots", "robots")
#: The default cell description (robot placements, tools, the paper's locations).
CELL_FILE = ROBOTS_DIR / "cell.toml"
#: Alembic's scripts: env.py, script.py.mako and versions/.
MIGRATIONS_DIR = _folder("migrations", "alembic")
