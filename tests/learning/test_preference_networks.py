"""The memory's viewpoint networks: state versions 1 and 2, journal replay, refusals."""

from __future__ import annotations

import json
import math

import pytest

from app.learning import MRAN, MRANError, PreferenceMemory
from app.learning.journaled_memory import JournaledMemory
from app.learning.preference_networks import PreferenceNetworks

KEY = ("ada", "laser_vibrometer")
B, C = [1.95, 0.3, 1.0], [1.9, -0.35, 0.8]


def _taught() -> PreferenceMemory:
    memory = PreferenceMemory()
    for _ in range(5):
        memory.train(*KEY, B, -0.02)
        memory.train(*KEY, C, None, azimuth=0.02, elevation=-0.02)
    return memory


def test_a_version_1_state_loads_as_zoom_only():
    net = MRAN(3)
    for _ in range(5):
        net.learn_error(B, -0.02)
    state = net.to_state()
    assert state["version"] == 1 and state["format"] == "mran"
    memory = PreferenceMemory()
    memory.load(*KEY, json.loads(json.dumps(state)))
    assert memory.calc(*KEY, B) == net.predict_one(B)
    assert memory.calc_viewpoint(*KEY, B) == (0.0, 0.0)
    assert memory.snapshot(*KEY)["state"] == state, "written back as version 1"


def test_version_2_round_trips_bit_for_bit():
    memory = _taught()
    state = memory.snapshot(*KEY)["state"]
    assert state["format"] == "preference-networks" and state["version"] == 2
    assert state["viewpoint"]["azimuth"]["format"] == "mran"
    text = json.dumps(state)
    other = PreferenceMemory()
    other.load(*KEY, json.loads(text))
    assert json.dumps(other.snapshot(*KEY)["state"]) == text
    for p in (B, C, [1.9, 0.0, 0.9]):
        assert other.calc(*KEY, p) == memory.calc(*KEY, p)
        assert other.calc_viewpoint(*KEY, p) == memory.calc_viewpoint(*KEY, p)
    az, el = other.calc_viewpoint(*KEY, C)
    assert az > 0.04 and el < -0.04 and abs(other.calc(*KEY, C)) < 1e-6  # 5 × 0.02, half-steps
    assert other.calc_viewpoint(*KEY, B)[0] < 1e-6, "B was taught the zoom only"
    assert other.n_units(*KEY) == memory.networks(*KEY).n_units == 3


def test_one_axis_only_is_a_null_network():
    memory = PreferenceMemory()
    memory.train(*KEY, C, None, elevation=0.02)
    state = memory.snapshot(*KEY)["state"]
    assert state["viewpoint"]["azimuth"] is None and state["viewpoint"]["elevation"] is not None
    assert PreferenceNetworks.from_state(state).predict_viewpoint(C)[0] == 0.0


@pytest.mark.parametrize(
    "damage",
    [
        lambda s: s.update(version=3),
        lambda s: s.pop("zoom"),
        lambda s: s.update(extra=1),
        lambda s: s["viewpoint"].pop("azimuth"),
        lambda s: s["viewpoint"].update(roll=None),
        lambda s: s["viewpoint"].update(azimuth=[]),
        lambda s: s["viewpoint"]["elevation"]["state"]["weights"].__setitem__(0, math.nan),
        lambda s: s["viewpoint"]["elevation"]["params"].update(n_inputs=2),
    ],
)
def test_a_malformed_version_2_state_is_refused_and_changes_nothing(damage):
    memory = _taught()
    state = json.loads(json.dumps(memory.snapshot(*KEY)["state"]))
    before = memory.snapshot(*KEY)
    damage(state)
    with pytest.raises(MRANError):
        memory.load(*KEY, state)
    assert memory.snapshot(*KEY) == before


def test_the_journal_replays_viewpoint_corrections_onto_a_newer_network():
    live = JournaledMemory()
    live.train(*KEY, B, -0.02)
    through = live.revision(*KEY)
    live.train(*KEY, C, None, azimuth=0.02)
    live.train(*KEY, C, 0.01, elevation=-0.02)
    entries = live.journal_after(*KEY, through)
    assert [(e.error, e.azimuth, e.elevation) for e in entries] == [(None, 0.02, None), (0.01, None, -0.02)]
    # Another cell's newer network (holding the first correction), then the replay.
    newer = PreferenceNetworks(MRAN(3))
    newer.learn_error(B, -0.02)
    live.install(*KEY, newer, through)
    expected = PreferenceNetworks(MRAN(3))
    expected.learn_error(B, -0.02)
    expected.learn_error(C, None, azimuth=0.02)
    expected.learn_error(C, 0.01, elevation=-0.02)
    assert live.snapshot(*KEY)["state"] == expected.to_state()


def test_a_bare_zoom_network_can_still_be_installed():
    live = JournaledMemory()
    net = MRAN(3)
    net.learn_error(B, -0.02)
    live.install(*KEY, net, 0)
    assert live.calc(*KEY, B) == net.predict_one(B)
    assert live.calc_viewpoint(*KEY, B) == (0.0, 0.0)
