"""Login tokens: random, URL-safe, stored only as their SHA-256."""

from __future__ import annotations

import secrets

from app.store.token_digest import token_digest

__all__ = ["TOKEN_BYTES", "new_token", "token_digest"]

TOKEN_BYTES = 32


def new_token() -> str:
    """A fresh random token (256 bits)."""
    return secrets.token_urlsafe(TOKEN_BYTES)
