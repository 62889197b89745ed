"""The control step commands what it commanded before it was made faster: both robots'
joint velocities and positions, the collision levels active, the clearances, the line of
sight, step by step along the benchmark courses, within 1e-9 of the record
``tests/data/control_step_reference.npz``.

The record was made with the step as it was before its hot path was reworked (issue
"a control step fast enough for a 1 kHz loop"), by ``support.step_trace.trace`` with the
same arguments. Remake it only for a deliberate change of behaviour, and say so.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from support.step_trace import FIELDS, trace

REFERENCE = Path(__file__).parents[1] / "data" / "control_step_reference.npz"
STEPS = 1500
TOLERANCE = 1e-9
DISCRETE = ("active_constraints", "visible")


@pytest.mark.parametrize("course", ["turns", "straight"])
def test_the_step_commands_what_it_did_before(course: str) -> None:
    reference = np.load(REFERENCE)
    now = trace(STEPS, turns=course == "turns")
    for name in FIELDS:
        recorded = reference[f"{course}/{name}"]
        assert now[name].shape == recorded.shape, name
        if name in DISCRETE:
            assert np.array_equal(now[name], recorded), name
        else:
            worst = float(np.max(np.abs(now[name] - recorded)))
            assert worst <= TOLERANCE, f"{name} differs by up to {worst:.3g}"
