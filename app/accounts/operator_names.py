"""What an operator name may be: the one rule, shared by the API and the command line.

A name appears in URLs (``/api/preferences/{operator}/{tool}``), in logs and on screen,
and is compared byte for byte. So it is 1–64 characters of ASCII letters, digits, ``_``,
``.`` and ``-``, beginning with a letter or a digit: no empty name, no ``/``, no ``.``
or ``..`` path segment, and none of the invisible or direction-changing Unicode
characters (``"admin\\u200b"``, ``"\\u202eadmin"``) that would make two accounts look
alike (OWASP Input Validation Cheat Sheet: allow-list validation).
"""

from __future__ import annotations

from typing import Annotated

from pydantic import Field, TypeAdapter, ValidationError

MAX_NAME_LENGTH = 64
NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.-]*$"

#: The operator-name type of every message that creates an account.
OperatorName = Annotated[str, Field(min_length=1, max_length=MAX_NAME_LENGTH, pattern=NAME_PATTERN)]
_operator_name = TypeAdapter(OperatorName)


def check_operator_name(name: object) -> str:
    """``name`` if it is a valid operator name; raises ``ValueError`` saying why not."""
    try:
        return _operator_name.validate_python(name, strict=True)
    except ValidationError as error:
        problem = error.errors()[0]["msg"]
        raise ValueError(
            f"invalid operator name {name!r}: {problem} (1-{MAX_NAME_LENGTH} "
            "ASCII letters, digits, '_', '.' or '-', beginning with a letter "
            "or digit)"
        ) from None


def is_operator_name(name: object) -> bool:
    """Whether ``name`` is a valid operator name (for rows stored before the rule)."""
    try:
        check_operator_name(name)
    except ValueError:
        return False
    return True
