"""The safety supervisor: when the robots may move and the memory may learn.

As MoveIt Servo and ROS's teleop_twist_joy do it (a halt on stale commands, motion only
with the enable button held), the robots move, and
the memory learns, only while all of these hold:

- no e-stop is latched (an e-stop latches until :meth:`SafetySupervisor.reset_estop`);
- a controlling connection is present and its latest input is fresh (younger than the
  input timeout by the server's clock); input that is late by a short gap only holds the
  robots (see below);
- that input holds the deadman;
- where a camera is configured (``video_halt``), the console sending it showed the camera's
  video, a frame younger than ``video_halt`` (no motion without sight);
- the loop has not missed its deadline too many ticks in a row;
- the loop has not stalled: no gap between two ticks longer than
  :func:`silence_limit_s` (a process starved of the CPU, stopped or swapping);
- after any halt other than a released deadman, after a new controller took over, and
  after the web side showed the robots halted (:meth:`SafetySupervisor.require_rearm`),
  the deadman has been released and pressed again (re-arming), so that a reconnecting
  client with a stuck button, a reset e-stop or a core that only seemed silent never
  restarts motion by itself.

A short gap in the input (a lost packet, TCP retransmitting on a lossy line) is a *hold*,
not a halt: while the robots run, input that turns older than the input timeout
stops them as any halt does (the joint velocities ramp down to standstill), but when fresh
input with the deadman held arrives within the resume window (``resume_window``, counted
from the moment the input turned stale) and no release was received in between, motion
resumes without a re-press. A longer gap, a release received in the gap, a new controller
or any other fault in between is a halt as before, and needs the re-press.

The supervisor is a pure state machine, stepped once per control tick. It also keeps who
latched the last e-stop and who reset it (operator names, for the state).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Literal

from app.loop.joystick import NEUTRAL, JoystickInput

Mode = Literal["running", "halted", "estop"]


def silence_limit_s(rate_hz: float) -> float:
    """The longest gap [s] between two ticks of a loop at ``rate_hz`` [Hz]: three periods
    plus 50 ms. A loop that stalls longer halts, and the web side shows a control process
    silent for longer as not responding."""
    return 3.0 / rate_hz + 0.05


@dataclass(frozen=True)
class InputSample:
    """One joystick message as the loop receives it."""

    seq: int
    joystick: JoystickInput
    received_at: float  # [s] server monotonic clock
    # [s] how old the camera video the console showed was when it sent this (None: it
    # shows none, or says nothing of it)
    video_age: float | None = None


@dataclass(frozen=True)
class Decision:
    """What the loop may do this tick."""

    mode: Mode
    halt_reason: str | None
    joystick: JoystickInput  # the input to act on (neutral unless running)
    holding: bool = False  # halted by late input that may yet resume without a re-press

    @property
    def move(self) -> bool:
        """Whether the robots may move (and the memory learn)."""
        return self.mode == "running"


class SafetySupervisor:
    """Decides, every tick, between running, halted and e-stop."""

    def __init__(
        self,
        input_timeout: float,
        deadline_misses_halt: int,
        stall_limit: float = float("inf"),
        video_halt: float | None = None,
        resume_window: float = 0.0,
    ) -> None:
        self.input_timeout = input_timeout  # [s]
        # [s] late input that turns fresh within this (after the timeout) resumes without a
        # re-press (0: every late input halts and needs it)
        self.resume_window = resume_window
        self.holds = 0  # holds begun since the start (a hold that ended in a halt counts)
        self._holding = False  # halted by late input, resumable without a re-press
        self.video_halt = video_halt  # [s] older camera video halts (None: no camera, or off)
        self.deadline_misses_halt = deadline_misses_halt
        self.stall_limit = stall_limit  # [s] a longer gap between ticks halts (inf: never)
        self._estop_reason: str | None = None
        self.estop_by: str | None = None  # who latched the last e-stop (None: the system)
        self.estop_reset_by: str | None = None  # who reset it (None while latched)
        self._needs_rearm = True
        self._releases_at_halt = 0  # re-armed once more releases than this were seen
        # The faults since motion last ran (the first, which stopped it, and the latest),
        # until re-armed.
        self._halt_causes: tuple[str, str] | None = None
        # Re-arms asked for from other threads, taken at the next tick (a deque: its
        # append and popleft are atomic).
        self._rearms_required: deque[tuple[str | None, int]] = deque()

    def estop(self, reason: str = "e-stop", by: str | None = None) -> None:
        """Latch an e-stop; the first reason (and who gave it: ``by``) is kept."""
        if self._estop_reason is None:
            self._estop_reason = reason
            self.estop_by = by
            self.estop_reset_by = None
        self._needs_rearm = True
        self._holding = False
        self._releases_at_halt = 2**62  # only releases after the reset count

    def require_rearm(self, cause: str | None, releases: int) -> None:
        """From any thread: halt at the next tick until the deadman is released and
        pressed, as after a fault named ``cause`` (None: a new controller, which is named
        no fault and none of the last controller's). ``releases`` is the count of
        releases received so far: only a later one re-arms."""
        self._rearms_required.append((cause, releases))

    def _hold_on_late_input(self, now: float, latest: InputSample) -> Decision | None:
        """The hold for input older than the timeout, or None when it is a halt: motion was
        not running with the deadman held, or the gap outlasted the resume window. (A
        release cannot come in the gap: a received release is fresh input.)"""
        if not self._holding:
            running = not self._needs_rearm and latest.joystick.deadman and not self._rearms_required
            if self.resume_window <= 0.0 or not running:
                return None
            self._holding = True
            self.holds += 1
        if now - latest.received_at - self.input_timeout > self.resume_window:
            return None  # evaluate halts it as stale input, and it needs the re-press
        window = self.resume_window * 1000.0
        return Decision(
            "halted", f"input late: holding, resumes if it returns within {window:.0f} ms", NEUTRAL, True
        )

    def _name_cause(self, cause: str) -> None:
        """Name ``cause`` as the latest fault (and as the first, if it is)."""
        first = self._halt_causes[0] if self._halt_causes else cause
        self._halt_causes = (first, cause)

    def reset_estop(self, by: str | None = None) -> bool:
        """Release the latch (motion still needs the deadman re-pressed); False if none.
        ``by`` is who reset it."""
        was_latched = self._estop_reason is not None
        if was_latched:
            self.estop_reset_by = by
        self._estop_reason = None
        self._halt_causes = None  # the e-stop and its reset are shown on their own
        self._needs_rearm = True
        self._holding = False
        self._releases_at_halt = 2**62
        return was_latched

    def evaluate(
        self,
        now: float,
        latest: InputSample | None,
        controller_connected: bool,
        consecutive_misses: int,
        releases: int,
        robot_fault: str | None = None,
        gap: float = 0.0,
    ) -> Decision:
        """The decision for the tick starting at ``now`` [s, monotonic].

        ``releases`` counts the inputs received with the deadman released; re-arming
        needs one received after the halt, even if the loop never sampled it.
        ``robot_fault`` is a robot driver's reason not to move (a lost RSI link, a refused
        command): it halts like stale input, and motion needs the deadman re-pressed after
        it clears. ``gap`` [s] is the time since the previous tick began: a loop that
        stalled for longer than :attr:`stall_limit` halts the same way, because motion
        after a stall the web side showed as "not responding" needs the operator's
        deliberate restart.
        """
        if self._estop_reason is not None:
            return Decision("estop", self._estop_reason, NEUTRAL)
        if self._releases_at_halt == 2**62:
            self._releases_at_halt = releases  # first tick after an e-stop or its reset
        reason = None
        if gap > self.stall_limit:  # first: it lasts one tick, a robot fault it caused longer
            reason = f"control loop stalled for {gap * 1000:.0f} ms"
        elif robot_fault is not None:
            reason = robot_fault
        elif consecutive_misses >= self.deadline_misses_halt:
            reason = f"{consecutive_misses} control deadlines missed in a row"
        elif not controller_connected:
            reason = "no controlling connection"
        elif latest is None:
            reason = "no input yet"
        elif now - latest.received_at > self.input_timeout:
            hold = self._hold_on_late_input(now, latest)
            if hold is not None:
                return hold
            reason = f"input older than {self.input_timeout * 1000:.0f} ms"
        elif self.video_halt is not None and (latest.video_age is None or latest.video_age > self.video_halt):
            shown = "none shown" if latest.video_age is None else f"{latest.video_age * 1000:.0f} ms old"
            reason = f"camera video lost ({shown})"
        self._holding = False  # fresh input ends a hold; any other fault makes it a halt
        if reason is not None:
            self._needs_rearm = True
            self._releases_at_halt = releases
            # A fault is named until re-armed; waiting for a controller or its first input
            # is none, and clears an earlier session's fault.
            if not controller_connected or latest is None:
                self._halt_causes = None
            else:
                self._name_cause(reason)
        while self._rearms_required:  # after this tick's own fault: a stall comes first
            cause, releases_then = self._rearms_required.popleft()
            self._needs_rearm = True
            # Only a release received after the request re-arms (one may already be in).
            self._releases_at_halt = max(self._releases_at_halt, releases_then)
            if cause is None:
                self._halt_causes = None
            else:
                self._name_cause(cause)
        if reason is not None:
            return Decision("halted", reason, NEUTRAL)
        assert latest is not None
        if self._needs_rearm and releases > self._releases_at_halt:
            self._needs_rearm = False
            self._halt_causes = None
        if not latest.joystick.deadman:
            return Decision("halted", "deadman released", NEUTRAL)
        if self._needs_rearm:
            # The cause stays in the reason: a stale-input halt lasts one tick, and an
            # operator who sees only "release and press" never learns why motion stopped.
            cause = ""
            if self._halt_causes is not None:
                first, last = self._halt_causes
                cause = f"{first}; " if first == last else f"{first}, then {last}; "
            return Decision("halted", f"{cause}release and press the deadman to resume", NEUTRAL)
        return Decision("running", None, latest.joystick)
