"""How the store keeps login tokens: only their SHA-256 digest, never the token itself
(a stolen copy of the database then opens no session)."""

from __future__ import annotations

import hashlib


def token_digest(token: str) -> str:
    """The SHA-256 hex digest kept in the database instead of the token."""
    return hashlib.sha256(token.encode()).hexdigest()
