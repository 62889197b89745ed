"""A new controller starts halted: its deadman must be released and pressed, even when
the hand-over and its first input all come between two ticks of the loop."""

from __future__ import annotations

import time

from app.control import CellController
from app.drivers.simulated_servo import simulated_drivers
from app.learning import PreferenceMemory
from app.loop.control_loop import ControlLoop
from app.loop.joystick import JoystickInput
from app.loop.learning_camera import LearningCamera, ZoomParameters
from app.loop.safety import InputSample, SafetySupervisor


def _input(seq: int, deadman: bool) -> InputSample:
    return InputSample(seq, JoystickInput(y=1.0 if deadman else 0.0, deadman=deadman), time.monotonic())


def test_a_hand_over_between_two_ticks_does_not_let_the_new_holder_move(cell) -> None:
    fr, gr = simulated_drivers(cell, 0.01)
    camera = LearningCamera(CellController(cell, fr, gr, 0.01), PreferenceMemory(), ZoomParameters())
    loop = ControlLoop(camera, SafetySupervisor(0.1, 100), 100.0, "ada", "laser_vibrometer")
    loop.set_controller_connected(True)
    loop.submit_input(_input(1, deadman=False))
    loop._tick()
    loop.submit_input(_input(2, deadman=True))
    loop._tick()
    assert loop.snapshot.decision.move, "ada drives"

    # bob takes over; his console's first input, the deadman held, comes before a tick.
    loop.set_operator("bob")
    loop.set_controller_connected(False)
    loop.set_controller_connected(True)
    loop.submit_input(_input(0, deadman=True))
    loop._tick()
    held = loop.snapshot.decision
    assert not held.move and held.halt_reason == "release and press the deadman to resume", (
        "no fault of ada's session is named to bob"
    )
    loop.submit_input(_input(1, deadman=False))
    loop._tick()
    loop.submit_input(_input(2, deadman=True))
    loop._tick()
    assert loop.snapshot.decision.move
