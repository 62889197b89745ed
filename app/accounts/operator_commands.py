"""``learning-camera operators add|list|remove``: the accounts, from the cell PC's shell."""

from __future__ import annotations

import getpass
import os

from app.accounts.operator_names import check_operator_name
from app.accounts.passwords import MAX_PASSWORD_LENGTH, MIN_PASSWORD_LENGTH, hash_password
from app.settings import Settings
from app.store.database import make_engine, upgrade
from app.store.repository import Repository, StoreError


def _repository(settings: Settings) -> Repository:
    settings.data_dir.mkdir(parents=True, exist_ok=True)
    url = settings.resolved_database_url
    upgrade(url)
    return Repository(make_engine(url))


def _new_password() -> str:
    given = os.environ.get("LCP_NEW_PASSWORD")
    if given is not None:
        return given
    first = getpass.getpass("Password: ")
    if getpass.getpass("Password again: ") != first:
        raise ValueError("the passwords differ")
    return first


def add_operator(settings: Settings, name: str, admin: bool) -> int:
    """Create an account (a name valid as for the API); the password comes from
    LCP_NEW_PASSWORD or a prompt."""
    try:
        name = check_operator_name(name)
        password = _new_password()
    except ValueError as error:
        print(f"learning-camera: {error}")
        return 1
    if not MIN_PASSWORD_LENGTH <= len(password) <= MAX_PASSWORD_LENGTH:
        print(f"learning-camera: a password needs {MIN_PASSWORD_LENGTH}-{MAX_PASSWORD_LENGTH} characters")
        return 1
    try:
        _repository(settings).create_operator(name, hash_password(password), "admin" if admin else "operator")
    except StoreError as error:
        print(f"learning-camera: {error}")
        return 1
    print(f"added {'admin' if admin else 'operator'} {name}")
    return 0


def list_operators(settings: Settings) -> int:
    """Print the accounts."""
    for record in _repository(settings).operators():
        print(f"{record.name}\t{record.role}\t{record.created_at:%Y-%m-%d %H:%M}")
    return 0


def remove_operator(settings: Settings, name: str) -> int:
    """Delete an account with its memories and corrections (any stored name, also one
    the name rule refuses: so a bad row can be removed)."""
    if not _repository(settings).remove_operator(name):
        print(f"learning-camera: no operator called {name!r}")
        return 1
    print(f"removed {name}")
    return 0
