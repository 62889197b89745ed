"""The default console (3D views on) in headless, software-rendered Chromium, driven for
60 s with an emulated gamepad (:mod:`app.bench.console_drive`): it drives, teaches and keeps
both views drawing. How fast it answers (the input age, the views' frame rates, the
halts a loaded machine makes) is ``learning-camera bench console``'s to report
(docs/performance.md), not this test's to assert.
"""

from __future__ import annotations

import json

import pytest
from support.browser_setup import SCREENSHOTS

from app.bench.console_drive import drive_console
from app.settings import Settings

pytestmark = [pytest.mark.browser, pytest.mark.slow]

DRIVE_S = 60.0  # [s]


def test_the_default_console_is_drivable_for_60_s_with_both_views_updating(browser, live_server, tmp_path):
    drive = drive_console(browser, live_server, DRIVE_S, screenshots=SCREENSHOTS)
    figures = drive.figures
    print("drive figures:", json.dumps(figures))
    (tmp_path / "drive-figures.json").write_text(json.dumps(figures, indent=2))
    # The observer saw the whole drive, at the observers' state rate (the default service's).
    assert len(drive.states) >= 0.9 * Settings().observer_state_rate_hz * DRIVE_S
    assert figures["gr_travelled_m"] > 1.0, figures  # the GR moved, back and forth, all along
    # Taught closer in the first 10 s, and kept in the memory.
    assert figures["learned_offset_min_m"] < -0.02 and drive.end["memory"]["units"] >= 1, figures
    assert min(drive.fps) > 1.0, figures  # both views kept drawing
    assert not drive.problems, drive.problems
