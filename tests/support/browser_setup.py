"""Shared by the browser tests: Chromium's path and flags, the emulated gamepad."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from app.bench.console_page import CHROMIUM, CHROMIUM_ARGS, EMULATED_GAMEPAD

__all__ = ["CHROMIUM", "CHROMIUM_ARGS", "EMULATED_GAMEPAD", "SCREENSHOTS", "chromium_or_skip"]

SCREENSHOTS = Path(__file__).resolve().parents[2] / "docs" / "screenshots"


def chromium_or_skip() -> str:
    """The Chromium binary; a clear skip outside CI when missing, a failure in CI."""
    if shutil.which(CHROMIUM) or os.path.exists(CHROMIUM):
        return CHROMIUM
    if os.environ.get("CI") == "true":
        pytest.fail(f"{CHROMIUM} is missing in CI (.ci/run installs Debian's chromium)")
    pytest.skip(f"browser tests need Debian's Chromium at {CHROMIUM} (apt-get install chromium)")
    raise AssertionError  # unreachable
