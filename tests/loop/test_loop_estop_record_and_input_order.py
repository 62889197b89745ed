"""The loop keeps who latched and who reset an e-stop, and never lets an older input
replace a newer one."""

from __future__ import annotations

import time

from app.control import CellController
from app.drivers.simulated_servo import simulated_drivers
from app.learning import PreferenceMemory
from app.loop.control_loop import ControlLoop
from app.loop.joystick import JoystickInput
from app.loop.learning_camera import LearningCamera, ZoomParameters
from app.loop.safety import InputSample, SafetySupervisor


def _loop(cell) -> ControlLoop:
    cell.select_tool("laser_vibrometer")
    fr, gr = simulated_drivers(cell, 0.01)
    camera = LearningCamera(
        CellController(cell, fr, gr, 0.01), PreferenceMemory(3), ZoomParameters(train_every=10)
    )
    return ControlLoop(camera, SafetySupervisor(0.1, 100), 100.0, "ada", "laser_vibrometer")


def test_the_supervisor_keeps_who_latched_and_who_reset():
    supervisor = SafetySupervisor(0.1, 100)
    supervisor.estop("from bob's console", by="bob")
    supervisor.estop("from the API", by="carol")  # the first latch is kept
    assert (supervisor.estop_by, supervisor.estop_reset_by) == ("bob", None)
    assert supervisor.reset_estop(by="ada") is True
    assert (supervisor.estop_by, supervisor.estop_reset_by) == ("bob", "ada")
    assert supervisor.reset_estop(by="carol") is False, "nothing latched"
    assert supervisor.estop_reset_by == "ada", "a reset of nothing changes nothing"
    supervisor.estop("internal error")  # the system
    assert (supervisor.estop_by, supervisor.estop_reset_by) == (None, None)


def test_the_snapshot_names_them(cell):
    loop = _loop(cell)
    loop.estop("stop", by="bob")
    loop._tick()
    assert (loop.snapshot.estop_by, loop.snapshot.estop_reset_by) == ("bob", None)
    assert loop.reset_estop(by="ada").result() is True
    loop._tick()
    assert (loop.snapshot.estop_by, loop.snapshot.estop_reset_by) == ("bob", "ada")


def test_an_older_input_never_replaces_a_newer_one(cell):
    loop = _loop(cell)
    loop.set_controller_connected(True)
    now = time.monotonic()
    newer = InputSample(10, JoystickInput(deadman=True), now)
    loop.submit_input(newer)
    loop.submit_input(InputSample(9, JoystickInput(0.0, 1.0, deadman=True), now))
    loop._tick()
    assert loop.snapshot.seq_ack == 10
    loop.submit_input(InputSample(11, JoystickInput(deadman=False), now))
    loop._tick()
    assert loop.snapshot.seq_ack == 11
    loop.set_controller_connected(False)  # a new holder starts its own count
    loop.set_controller_connected(True)
    loop.submit_input(InputSample(0, JoystickInput(deadman=False), time.monotonic()))
    loop._tick()
    assert loop.snapshot.seq_ack == 0
