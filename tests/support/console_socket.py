"""A console's websocket for the end-to-end tests: the benches' scripted console
(:class:`app.bench.console_client.ConsoleClient`), under the name the tests use."""

from __future__ import annotations

from app.bench.console_client import NEUTRAL_AXES, ConsoleClient

__all__ = ["NEUTRAL_AXES", "ConsoleSocket"]

ConsoleSocket = ConsoleClient
