"""Packages and package data of the wheel; everything else is in pyproject.toml.

The repository keeps the console page, the cell's robot files and the migrations in top-level
folders (``static/``, ``robots/``, ``alembic/``). The wheel carries them inside the ``app``
package, mapped here at build time, so that an installed service finds them next to its code
(``app/resources.py`` says where each one is, in a wheel and in a checkout).
"""

from setuptools import find_namespace_packages, find_packages, setup

#: Package in the wheel (``app/static`` …) → the repository's top-level folder it is built from.
BUNDLED_FOLDERS = {"app.static": "static", "app.robots": "robots", "app.migrations": "alembic"}


def bundled_packages() -> list[str]:
    """The bundled folders and their sub-folders (``alembic/versions``) as packages of the wheel."""
    return [
        name
        for package, folder in BUNDLED_FOLDERS.items()
        for name in (package, *(f"{package}.{sub}" for sub in
                                find_namespace_packages(where=folder, exclude=["*__pycache__*"])))
    ]


setup(
    packages=[*find_packages(include=["app", "app.*"]), *bundled_packages()],
    package_dir=BUNDLED_FOLDERS,  # sub-folders follow their parent's mapping
    package_data={package: ["**/*"] for package in BUNDLED_FOLDERS},
    exclude_package_data={package: ["*.pyc"] for package in BUNDLED_FOLDERS},
)
