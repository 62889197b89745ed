"""The operator's hand on the zoom axis: push, let go, look, nudge; or give up."""

from __future__ import annotations

import pytest

from app.experiments.zoom_correction import HandParameters, ZoomHand
from app.experiments.zoom_plant import ZoomPlant

DT = 0.01  # [s]
MAX_CHANGE = 0.02  # [m] per policy tick of 10 control ticks at full deflection


def correct(aim: float, *, deaf: bool = False) -> tuple[ZoomHand, float, int]:
    """Algorithm 1's arithmetic over the lag plant; returns the hand, distance, ticks."""
    plant, zoom, hand = ZoomPlant(DT, distance=1.0, position_noise=0.0), 1.0, ZoomHand(aim, DT)
    measured, ticks = plant.distance, 0
    while not hand.done:
        j = hand.axis(measured)
        if ticks % 10 == 0 and not deaf:
            zoom += j * MAX_CHANGE
        measured = plant.step(None, zoom).zoom_distance  # type: ignore[arg-type]
        ticks += 1
    return hand, measured, ticks


def test_hand_settles_within_its_band_after_the_overshoot():
    hand, measured, _ = correct(0.5)
    assert hand.satisfied
    assert measured == pytest.approx(0.5, abs=HandParameters().satisfied)
    assert hand.pushes >= 2  # full deflection overshoots the lagging camera; a nudge takes it back


def test_hand_is_satisfied_at_once_when_the_picture_is_right():
    hand = ZoomHand(1.0, DT)
    assert hand.axis(1.005) == 0.0
    assert hand.done and hand.satisfied and hand.pushes == 0


def test_hand_gives_up_when_the_zoom_does_not_respond():
    hand, measured, _ = correct(0.5, deaf=True)
    assert hand.done and not hand.satisfied
    assert measured == pytest.approx(1.0)
    assert hand.pushing_time == pytest.approx(HandParameters().give_up_time, abs=2 * DT)
