"""Shared by the browser tests: Chromium's path and flags, the emulated gamepad."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
SCREENSHOTS = Path(__file__).resolve().parents[2] / "docs" / "screenshots"

# A standard-mapping gamepad whose axes and buttons the test sets with window.__setPad.
EMULATED_GAMEPAD = """
(() => {
  const pad = {id: "Emulated pad (STANDARD GAMEPAD)", index: 0, connected: true, mapping: "standard",
               timestamp: 0, axes: [0, 0, 0, 0],
               buttons: Array.from({length: 17}, () => ({pressed: false, touched: false, value: 0}))};
  let announced = false;
  navigator.getGamepads = () => (announced ? [pad] : [null]);
  window.__setPad = (axes, pressed) => {
    pad.axes = axes.slice();
    pad.buttons.forEach((b, i) => { b.pressed = pressed.includes(i); b.value = b.pressed ? 1 : 0; });
    pad.timestamp = performance.now();
    if (!announced) {
      announced = true;
      const event = new Event("gamepadconnected");
      event.gamepad = pad;
      window.dispatchEvent(event);
    }
  };
})();
"""


def chromium_or_skip() -> str:
    """The Chromium binary; a clear skip outside CI when missing, a failure in CI."""
    if shutil.which(CHROMIUM) or os.path.exists(CHROMIUM):
        return CHROMIUM
    if os.environ.get("CI") == "true":
        pytest.fail(f"{CHROMIUM} is missing in CI (.ci/run installs Debian's chromium)")
    pytest.skip(f"browser tests need Debian's Chromium at {CHROMIUM} (apt-get install chromium)")
    raise AssertionError  # unreachable
