"""Late input holds the robots, and input that returns soon resumes without a re-press."""

from __future__ import annotations

from app.loop.joystick import JoystickInput
from app.loop.safety import InputSample, SafetySupervisor

TIMEOUT = 0.1  # [s]
RESUME = 0.5  # [s]


def _sample(at: float, deadman: bool, x: float = 0.0) -> InputSample:
    return InputSample(int(at * 1000), JoystickInput(x=x, deadman=deadman), at)


def _running(resume_window: float = RESUME) -> SafetySupervisor:
    """A supervisor armed (released, then pressed) and running at t = 0.02 s."""
    supervisor = SafetySupervisor(TIMEOUT, 100, resume_window=resume_window)
    supervisor.evaluate(0.0, _sample(0.0, False), True, 0, releases=1)
    assert supervisor.evaluate(0.02, _sample(0.02, True, x=0.5), True, 0, releases=1).move
    return supervisor


def test_late_input_holds_with_neutral_axes_and_resumes_without_a_re_press():
    supervisor = _running()
    held = supervisor.evaluate(0.2, _sample(0.02, True, x=0.5), True, 0, releases=1)
    assert not held.move and held.holding and held.joystick.x == 0.0
    assert held.halt_reason == "input late: holding, resumes if it returns within 500 ms"
    assert supervisor.holds == 1
    still = supervisor.evaluate(0.5, _sample(0.02, True, x=0.5), True, 0, releases=1)
    assert still.holding and supervisor.holds == 1, "one gap is one hold"
    resumed = supervisor.evaluate(0.55, _sample(0.54, True, x=0.5), True, 0, releases=1)
    assert resumed.move and resumed.joystick.x == 0.5 and not resumed.holding


def test_a_gap_longer_than_the_window_halts_and_needs_the_re_press():
    supervisor = _running()
    assert supervisor.evaluate(0.6, _sample(0.02, True), True, 0, 1).holding  # 480 ms late
    halted = supervisor.evaluate(0.63, _sample(0.02, True), True, 0, 1)  # 510 ms late
    assert not halted.move and not halted.holding and halted.halt_reason == "input older than 100 ms"
    back = supervisor.evaluate(1.1, _sample(1.1, True), True, 0, 1)
    assert not back.move and "release and press the deadman" in back.halt_reason
    assert "input older than 100 ms" in back.halt_reason, "the cause stays named"
    supervisor.evaluate(1.12, _sample(1.12, False), True, 0, 2)
    assert supervisor.evaluate(1.14, _sample(1.14, True), True, 0, 2).move


def test_a_one_second_gap_halts():
    supervisor = _running()
    assert supervisor.evaluate(0.2, _sample(0.02, True), True, 0, 1).holding
    late = supervisor.evaluate(1.2, _sample(0.02, True), True, 0, 1)
    assert not late.move and not late.holding
    assert not supervisor.evaluate(1.21, _sample(1.21, True), True, 0, 1).move


def test_a_release_that_arrives_after_the_gap_is_obeyed():
    supervisor = _running()
    assert supervisor.evaluate(0.2, _sample(0.02, True), True, 0, 1).holding
    released = supervisor.evaluate(0.3, _sample(0.3, False), True, 0, 2)
    assert not released.move and released.halt_reason == "deadman released"
    assert supervisor.evaluate(0.32, _sample(0.32, True), True, 0, 2).move, "a press resumes, as always"


def test_a_new_controller_in_the_gap_is_a_halt():
    supervisor = _running()
    assert supervisor.evaluate(0.2, _sample(0.02, True), True, 0, 1).holding
    assert (
        supervisor.evaluate(0.25, _sample(0.02, True), False, 0, 1).halt_reason == "no controlling connection"
    )
    back = supervisor.evaluate(0.3, _sample(0.3, True), True, 0, 1)
    assert not back.move and "release and press" in back.halt_reason


def test_a_re_arm_asked_for_in_the_gap_is_obeyed_when_input_returns():
    supervisor = _running()
    assert supervisor.evaluate(0.2, _sample(0.02, True), True, 0, 1).holding
    supervisor.require_rearm("the web side showed the robots halted", 1)
    back = supervisor.evaluate(0.3, _sample(0.3, True), True, 0, 1)
    assert not back.move and "release and press" in back.halt_reason


def test_no_hold_without_motion_before_the_gap_or_with_the_window_off():
    idle = SafetySupervisor(TIMEOUT, 100, resume_window=RESUME)
    idle.evaluate(0.0, _sample(0.0, True), True, 0, releases=0)  # never armed
    assert not idle.evaluate(0.2, _sample(0.0, True), True, 0, 0).holding
    off = _running(resume_window=0.0)
    decision = off.evaluate(0.2, _sample(0.02, True), True, 0, 1)
    assert not decision.holding and decision.halt_reason == "input older than 100 ms" and off.holds == 0


def test_an_estop_in_the_gap_latches_and_ends_the_hold():
    supervisor = _running()
    assert supervisor.evaluate(0.2, _sample(0.02, True), True, 0, 1).holding
    supervisor.estop("e-stop from ada's console", by="ada")
    assert supervisor.evaluate(0.25, _sample(0.24, True), True, 0, 1).mode == "estop"
    supervisor.reset_estop(by="ada")
    back = supervisor.evaluate(0.3, _sample(0.3, True), True, 0, 1)
    assert not back.move and "release and press" in back.halt_reason
