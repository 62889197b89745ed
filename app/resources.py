"""Where the service's own files are: the console page, the cell's robot files, the migrations.

The repository keeps them in top-level folders, ``static/``, ``robots/`` and ``alembic/``; the
wheel carries them inside the package as ``app/static``, ``app/robots`` and ``app/migrations``
(hatchling's ``force-include`` in pyproject.toml). Each is found from this package's folder,
never from the working directory.
"""

from __future__ import annotations

from pathlib import Path

#: The folder of the ``app`` package: an installed wheel's, or the checkout's ``app/``.
_PACKAGE = Path(__file__).parent


def _folder(in_wheel: str, in_checkout: str) -> Path:
    """``app/<in_wheel>`` if the package has it (an installed wheel), else the checkout's
    top-level ``<in_checkout>/`` next to ``app/`` (a checkout, or an editable install).

    An editable install (``pip install -e .``) imports ``app`` from the checkout: hatchling's
    editable wheel puts the checkout on ``sys.path``. It does copy the force-included folders
    to ``site-packages/app/…`` as well, but that ``app/`` has no ``__init__.py``, so the
    checkout's package is the one imported, and ``app/<in_wheel>`` is not in it. The checkout's
    own folders are the ones to read: an edit to them takes effect without a reinstall.
    """
    bundled = _PACKAGE / in_wheel
    return bundled if bundled.is_dir() else _PACKAGE.parent / in_checkout


#: The console page: index.html and its CSS and JavaScript modules.
STATIC_DIR = _folder("static", "static")
#: The URDFs of the robots and the process structure, and the cell description.
ROBOTS_DIR = _folder("robots", "robots")
#: The default cell description (robot placements, tools, the paper's locations).
CELL_FILE = ROBOTS_DIR / "cell.toml"
#: Alembic's scripts: env.py, script.py.mako and versions/.
MIGRATIONS_DIR = _folder("migrations", "alembic")
