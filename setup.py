"""Packages and package data of the wheel; everything else is in pyproject.toml.

The repository keeps the console page, the cell's robot files and the migrations in top-level
folders (``static/``, ``robots/``, ``alembic/``). The wheel carries them inside the ``app``
package, mapped here at build time, so that an installed service finds them next to its code
(``app/resources.py`` says where each one is, in a wheel and in a checkout).
"""

from setuptools import find_packages, setup

#: Package in the wheel (``app/static`` …) → the repository's top-level folder it is built from.
BUNDLED_FOLDERS = {"app.static": "static", "app.robots": "robots", "app.migrations": "alembic"}

setup(
    packages=[*find_packages(include=["app", "app.*"]), *BUNDLED_FOLDERS],
    package_dir=BUNDLED_FOLDERS,
    package_data={package: ["**/*"] for package in BUNDLED_FOLDERS},
    exclude_package_data={package: ["*.pyc"] for package in BUNDLED_FOLDERS},
)
