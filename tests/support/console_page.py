"""The console page in Chromium for the browser tests: the benches' helpers
(:mod:`app.bench.console_page`)."""

from __future__ import annotations

from app.bench.console_page import (
    keep_driving,
    open_console,
    read_state,
    session_token,
    set_pad,
    wait_for,
    wait_for_views,
)

__all__ = [
    "keep_driving",
    "open_console",
    "read_state",
    "session_token",
    "set_pad",
    "wait_for",
    "wait_for_views",
]
