"""The safety supervisor as a state machine: when the robots may move."""

from __future__ import annotations

from app.loop.joystick import JoystickInput
from app.loop.safety import InputSample, SafetySupervisor, silence_limit_s

TIMEOUT = 0.1  # [s]


def _sample(at: float, deadman: bool, seq: int = 0, **axes: float) -> InputSample:
    return InputSample(seq, JoystickInput(deadman=deadman, **axes), at)


def _armed() -> tuple[SafetySupervisor, int]:
    supervisor = SafetySupervisor(TIMEOUT, deadline_misses_halt=100)
    supervisor.evaluate(0.0, _sample(0.0, False), True, 0, releases=1)
    return supervisor, 1


def _armed_with_stall_limit(limit: float) -> SafetySupervisor:
    supervisor = SafetySupervisor(TIMEOUT, 100, stall_limit=limit)
    supervisor.evaluate(0.0, _sample(0.0, False), True, 0, releases=1)
    return supervisor


def _re_armed(supervisor: SafetySupervisor, at: float, releases: int) -> bool:
    """Release then press the deadman at ``at`` [s]: whether the press moves."""
    supervisor.evaluate(at, _sample(at, False), True, 0, releases + 1, gap=0.01)
    return supervisor.evaluate(at + 0.01, _sample(at + 0.01, True), True, 0, releases + 1, gap=0.01).move


def test_nothing_moves_before_any_input_or_controller():
    supervisor = SafetySupervisor(TIMEOUT, 100)
    assert supervisor.evaluate(0.0, None, False, 0, 0).halt_reason == "no controlling connection"
    assert supervisor.evaluate(0.0, None, True, 0, 0).halt_reason == "no input yet"


def test_a_first_input_with_the_deadman_already_held_does_not_move():
    supervisor = SafetySupervisor(TIMEOUT, 100)
    decision = supervisor.evaluate(0.0, _sample(0.0, True), True, 0, releases=0)
    assert not decision.move and "release and press" in decision.halt_reason


def test_fresh_input_with_the_deadman_runs_and_passes_the_axes():
    supervisor, releases = _armed()
    decision = supervisor.evaluate(0.05, _sample(0.04, True, x=0.5), True, 0, releases)
    assert decision.move and decision.joystick.x == 0.5


def test_released_deadman_halts_with_neutral_axes():
    supervisor, releases = _armed()
    decision = supervisor.evaluate(0.05, _sample(0.04, False, x=0.5), True, 0, releases)
    assert not decision.move and decision.joystick.x == 0.0
    assert decision.halt_reason == "deadman released"


def test_stale_input_halts_and_needs_a_fresh_press():
    supervisor, releases = _armed()
    stale = supervisor.evaluate(0.2, _sample(0.05, True), True, 0, releases)
    assert not stale.move and "older than 100 ms" in stale.halt_reason
    again = supervisor.evaluate(0.25, _sample(0.24, True), True, 0, releases)
    assert not again.move, "fresh input with the deadman still held does not resume"
    supervisor.evaluate(0.26, _sample(0.26, False), True, 0, releases + 1)
    assert supervisor.evaluate(0.27, _sample(0.27, True), True, 0, releases + 1).move


def test_a_stalled_loop_halts_even_on_fresh_input_and_needs_a_fresh_press():
    """A process starved or stopped for longer than the web side's silence limit: the
    input drained on resuming is fresh, yet motion waits for the operator's re-press."""
    limit = silence_limit_s(100.0)
    assert limit == 0.08
    supervisor = _armed_with_stall_limit(limit)
    assert supervisor.evaluate(0.01, _sample(0.01, True), True, 0, 1, gap=limit).move, (
        "a gap of the limit itself is no stall"
    )
    stalled = supervisor.evaluate(0.5, _sample(0.5, True), True, 0, 1, gap=0.49)
    assert not stalled.move and stalled.halt_reason == "control loop stalled for 490 ms"
    held = supervisor.evaluate(0.51, _sample(0.51, True), True, 0, 1, gap=0.01)
    assert held.halt_reason == ("control loop stalled for 490 ms; release and press the deadman to resume")
    assert _re_armed(supervisor, 0.52, releases=1)


def test_without_a_stall_limit_no_gap_halts():
    supervisor, releases = _armed()
    assert supervisor.evaluate(5.0, _sample(5.0, True), True, 0, releases, gap=5.0).move


def test_the_fault_that_halted_stays_in_the_reason_until_re_armed():
    """A stale-input halt lasts one tick; the reason the operator reads afterwards says it."""
    supervisor, releases = _armed()
    supervisor.evaluate(0.2, _sample(0.05, True), True, 0, releases)
    held = supervisor.evaluate(0.25, _sample(0.24, True), True, 0, releases)
    assert held.halt_reason == "input older than 100 ms; release and press the deadman to resume"
    supervisor.evaluate(0.26, _sample(0.26, False), True, 0, releases + 1)
    assert supervisor.evaluate(0.27, _sample(0.27, True), True, 0, releases + 1).move
    supervisor.evaluate(0.28, _sample(0.28, True), True, 0, releases + 1, robot_fault="link lost")
    after = supervisor.evaluate(0.29, _sample(0.29, True), True, 0, releases + 1)
    assert after.halt_reason == "link lost; release and press the deadman to resume", (
        "only the faults since the last re-arm are shown"
    )
    supervisor.evaluate(0.30, _sample(0.30, False), True, 0, releases + 2)
    supervisor.evaluate(0.31, _sample(0.31, True), True, 0, releases + 2)
    supervisor.evaluate(0.32, _sample(0.32, False), True, 0, releases + 2)
    again = supervisor.evaluate(0.33, _sample(0.33, True), True, 0, releases + 2)
    assert again.move, "a plain release is no fault: nothing to re-arm"


def test_the_reason_names_the_first_fault_and_the_latest_until_re_armed():
    supervisor = _armed_with_stall_limit(0.08)
    assert supervisor.evaluate(0.01, _sample(0.01, True), True, 0, 1).move
    stalled = supervisor.evaluate(0.31, _sample(0.01, True), True, 0, 1, gap=0.3)
    assert stalled.halt_reason == "control loop stalled for 300 ms"
    late = supervisor.evaluate(0.32, _sample(0.01, True), True, 0, 1, gap=0.01)
    assert late.halt_reason == "input older than 100 ms", "a halting tick says what halts it now"
    held = supervisor.evaluate(0.33, _sample(0.33, True), True, 0, 1, gap=0.01)
    assert held.halt_reason == (
        "control loop stalled for 300 ms, then input older than "
        "100 ms; release and press the deadman to resume"
    )
    assert _re_armed(supervisor, 0.34, releases=1)


def test_a_stall_is_named_before_the_robot_fault_it_caused():
    supervisor = _armed_with_stall_limit(0.08)
    fault = "FR robot link lost"
    first = supervisor.evaluate(0.31, _sample(0.31, True), True, 0, 1, fault, gap=0.3)
    assert first.halt_reason == "control loop stalled for 300 ms", "the stall lasts one tick"
    assert supervisor.evaluate(0.32, _sample(0.32, True), True, 0, 1, fault).halt_reason == fault
    held = supervisor.evaluate(0.33, _sample(0.33, True), True, 0, 1)
    assert held.halt_reason == (
        "control loop stalled for 300 ms, then FR robot link lost; release and press the deadman to resume"
    )


def test_a_re_arm_required_from_another_thread_halts_at_the_next_tick_naming_its_cause():
    supervisor, releases = _armed()
    assert supervisor.evaluate(0.01, _sample(0.01, True), True, 0, releases).move
    supervisor.require_rearm("control process not responding", releases)
    held = supervisor.evaluate(0.02, _sample(0.02, True), True, 0, releases)
    assert not held.move
    assert held.halt_reason == ("control process not responding; release and press the deadman to resume")
    supervisor.evaluate(0.03, _sample(0.03, False), True, 0, releases + 1)
    assert supervisor.evaluate(0.04, _sample(0.04, True), True, 0, releases + 1).move


def test_a_re_arm_for_a_new_controller_names_no_fault_and_forgets_the_last_ones():
    supervisor, releases = _armed()
    supervisor.evaluate(0.2, _sample(0.05, True), True, 0, releases)  # a stale-input halt
    supervisor.require_rearm(None, releases + 5)  # a new controller, its first input already in
    held = supervisor.evaluate(0.21, _sample(0.21, True), True, 0, releases + 5)
    assert held.halt_reason == "release and press the deadman to resume"
    supervisor.evaluate(0.22, _sample(0.22, True), True, 0, releases + 5)
    assert not supervisor.evaluate(0.23, _sample(0.23, True), True, 0, releases + 5).move, (
        "releases counted before the hand-over do not re-arm"
    )
    supervisor.evaluate(0.24, _sample(0.24, False), True, 0, releases + 6)
    assert supervisor.evaluate(0.25, _sample(0.25, True), True, 0, releases + 6).move


def test_a_release_after_the_hand_over_re_arms_even_before_the_next_tick():
    supervisor, releases = _armed()
    supervisor.require_rearm(None, releases)  # the hand-over; then a release, then a press
    supervisor.evaluate(0.21, _sample(0.21, False), True, 0, releases + 1)
    assert supervisor.evaluate(0.22, _sample(0.22, True), True, 0, releases + 1).move


def test_waiting_for_a_first_input_is_no_fault_to_report():
    supervisor = SafetySupervisor(TIMEOUT, 100)
    supervisor.evaluate(0.0, None, False, 0, 0)
    supervisor.evaluate(0.01, None, True, 0, 0)
    first = supervisor.evaluate(0.02, _sample(0.02, True), True, 0, releases=0)
    assert first.halt_reason == "release and press the deadman to resume"


def test_a_new_controller_is_not_shown_the_fault_of_the_last_session():
    supervisor, releases = _armed()
    supervisor.evaluate(0.2, _sample(0.05, True), True, 0, releases)  # stale: a fault
    supervisor.evaluate(0.3, None, False, 0, releases)  # the controller left
    supervisor.evaluate(100.0, None, True, 0, releases)  # another took control
    first = supervisor.evaluate(100.01, _sample(100.01, True), True, 0, releases)
    assert first.halt_reason == "release and press the deadman to resume"


def test_an_estop_reset_shows_no_earlier_fault():
    supervisor, releases = _armed()
    supervisor.evaluate(0.2, _sample(0.05, True), True, 0, releases)
    supervisor.estop("pressed")
    supervisor.reset_estop()
    after = supervisor.evaluate(0.3, _sample(0.3, True), True, 0, releases)
    assert after.halt_reason == "release and press the deadman to resume"


def test_a_release_between_two_ticks_counts_even_if_never_sampled():
    supervisor = SafetySupervisor(TIMEOUT, 100)
    supervisor.evaluate(0.0, None, True, 0, releases=0)
    # The release arrived and was overwritten by a press before the next tick.
    assert supervisor.evaluate(0.01, _sample(0.01, True), True, 0, releases=1).move


def test_estop_latches_until_reset_and_then_needs_a_fresh_press():
    supervisor, releases = _armed()
    supervisor.estop("button")
    for t in (0.01, 0.02, 0.03):
        decision = supervisor.evaluate(t, _sample(t, True), True, 0, releases + 5)
        assert decision.mode == "estop" and decision.halt_reason == "button"
    assert supervisor.reset_estop()
    after = supervisor.evaluate(0.04, _sample(0.04, True), True, 0, releases + 5)
    assert after.mode == "halted", "a reset never restarts motion by itself"
    supervisor.evaluate(0.05, _sample(0.05, False), True, 0, releases + 6)
    assert supervisor.evaluate(0.06, _sample(0.06, True), True, 0, releases + 6).move


def test_the_first_estop_reason_is_kept():
    supervisor = SafetySupervisor(TIMEOUT, 100)
    supervisor.estop("first")
    supervisor.estop("second")
    assert supervisor.evaluate(0.0, None, True, 0, 0).halt_reason == "first"


def test_too_many_missed_deadlines_halt():
    supervisor, releases = _armed()
    decision = supervisor.evaluate(0.05, _sample(0.04, True), True, 100, releases)
    assert not decision.move and "100 control deadlines" in decision.halt_reason


def test_losing_the_controller_halts():
    supervisor, releases = _armed()
    decision = supervisor.evaluate(0.05, _sample(0.04, True), False, 0, releases)
    assert decision.halt_reason == "no controlling connection"


def _video_sample(at: float, deadman: bool, video_age: float | None) -> InputSample:
    return InputSample(0, JoystickInput(deadman=deadman), at, video_age)


def test_with_a_camera_the_robots_move_only_while_the_console_shows_its_video():
    supervisor = SafetySupervisor(TIMEOUT, 100, video_halt=0.5)
    supervisor.evaluate(0.0, _video_sample(0.0, False, 0.03), True, 0, releases=1)
    assert supervisor.evaluate(0.02, _video_sample(0.02, True, 0.03), True, 0, 1).move
    lost = supervisor.evaluate(0.04, _video_sample(0.04, True, 0.6), True, 0, 1)
    assert not lost.move and lost.halt_reason == "camera video lost (600 ms old)"
    # The video back, the deadman still held: halted until it is released and pressed.
    back = supervisor.evaluate(0.06, _video_sample(0.06, True, 0.03), True, 0, 1)
    assert not back.move and back.halt_reason.startswith("camera video lost (600 ms old); release and press")
    supervisor.evaluate(0.08, _video_sample(0.08, False, 0.03), True, 0, 2)
    assert supervisor.evaluate(0.1, _video_sample(0.1, True, 0.03), True, 0, 2).move


def test_with_a_camera_a_console_that_shows_no_video_does_not_move():
    supervisor = SafetySupervisor(TIMEOUT, 100, video_halt=0.5)
    supervisor.evaluate(0.0, _video_sample(0.0, False, None), True, 0, releases=1)
    decision = supervisor.evaluate(0.02, _video_sample(0.02, True, None), True, 0, 1)
    assert not decision.move and decision.halt_reason.startswith("camera video lost (none shown)")


def test_without_a_camera_the_video_age_is_not_asked_for():
    supervisor, releases = _armed()
    assert supervisor.evaluate(0.02, _video_sample(0.02, True, None), True, 0, releases).move
    assert supervisor.evaluate(0.04, _video_sample(0.04, True, 99.0), True, 0, releases).move
