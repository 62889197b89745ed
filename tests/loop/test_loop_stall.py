"""A control loop that stalls (its process starved, stopped or swapping) halts, moves no
axis by more than a tick's step on resuming, and waits for the deadman re-pressed."""

from __future__ import annotations

import threading
import time

import numpy as np
from support.polling import wait_until

from app.control import CellController
from app.drivers.simulated_servo import simulated_drivers
from app.learning import PreferenceMemory
from app.loop.control_loop import ControlLoop, LoopSnapshot
from app.loop.joystick import JoystickInput
from app.loop.learning_camera import LearningCamera, ZoomParameters
from app.loop.safety import InputSample, SafetySupervisor, silence_limit_s

RATE_HZ = 100.0
STALL_S = 0.3  # [s] the loop thread held between two ticks


class _Operator:
    """Feeds fresh input at 100 Hz from a thread of its own, as the web side would."""

    def __init__(self, loop: ControlLoop) -> None:
        self.loop, self.seq, self.deadman = loop, 0, False
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.is_set():
            self.seq += 1
            joystick = JoystickInput(deadman=self.deadman, y=1.0 if self.deadman else 0.0)
            self.loop.submit_input(InputSample(self.seq, joystick, time.monotonic()))
            time.sleep(0.01)

    def __enter__(self) -> _Operator:
        self._thread.start()
        return self

    def __exit__(self, *_exc: object) -> None:
        self._stop.set()
        self._thread.join()


def test_a_stall_halts_without_a_jump_and_needs_the_deadman_re_pressed(cell) -> None:
    fr, gr = simulated_drivers(cell, 1.0 / RATE_HZ)
    camera = LearningCamera(CellController(cell, fr, gr, 1.0 / RATE_HZ), PreferenceMemory(), ZoomParameters())
    supervisor = SafetySupervisor(0.1, 100, stall_limit=silence_limit_s(RATE_HZ))
    loop = ControlLoop(camera, supervisor, RATE_HZ, "admin", "laser_vibrometer")
    snapshots: list[LoopSnapshot] = []
    loop.add_tick_listener(snapshots.append)
    loop.set_controller_connected(True)
    loop.start()
    try:
        with _Operator(loop) as operator:
            wait_until(lambda: loop.snapshot.decision.halt_reason == "deadman released")
            operator.deadman = True
            wait_until(lambda: loop.snapshot.decision.move)
            time.sleep(0.5)  # at speed
            marks: list[int] = []
            # The thread is held between two ticks; the next snapshot is the first after it.
            loop.call(lambda: (marks.append(len(snapshots)), time.sleep(STALL_S)))
            before = marks[0]
            wait_until(lambda: len(snapshots) > before + 30)
            time.sleep(0.3)  # fresh input with the deadman held all along
            held = loop.snapshot.decision

            steps = [
                np.abs(b.report.cell.gr_q - a.report.cell.gr_q).max()
                for a, b in zip(snapshots[before - 30 :], snapshots[before - 29 :], strict=False)
            ]
            largest_running = max(steps[:29])
            assert largest_running > 1e-4, "the robot was moving before the stall"
            assert max(steps[29:]) <= largest_running * 1.01, "a jump after the stall"
            stalled = snapshots[before].decision
            assert not stalled.move, "the tick after the stall halts"
            assert stalled.halt_reason.startswith("control loop stalled for"), stalled.halt_reason
            assert int(stalled.halt_reason.split()[4]) >= STALL_S * 1000 - 10
            assert not held.move and "stalled" in held.halt_reason
            assert "release and press the deadman" in held.halt_reason

            operator.deadman = False
            wait_until(lambda: loop.snapshot.decision.halt_reason == "deadman released")
            operator.deadman = True
            wait_until(lambda: loop.snapshot.decision.move)
    finally:
        loop.stop()
