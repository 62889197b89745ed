"""The RSI driver of one KUKA robot: a :class:`~app.control.robot_driver.RobotDriver` over UDP.

The controller (the UDP client) sends a ``<Rob>`` datagram every RSI cycle (4 ms at
``#IPO_FAST``, 12 ms at ``#IPO``) and expects the ``<Sen>`` answer within that cycle
(KUKA.RobotSensorInterface manual; ROS-Industrial kuka_rsi_hw_interface documentation).
The answering runs in a thread of its own that does nothing but receive, advance the
setpoint trajectory one cycle and send: the control loop only stores commands, so a slow
control tick never delays an answer.

Setpoints: a KR C4 takes every answer as its next interpolation point and monitors the
axes' acceleration and following error, so every answer is the next sample of one
jerk-limited trajectory (:mod:`app.drivers.setpoint_trajectory`, Ruckig). While the loop
commands, the trajectory tracks its latest command (position and velocity) extrapolated to
the sample's time; when it holds, faults or asks for a clean stop, the trajectory ramps to
standstill within the axis limits (velocity of the URDF times ``speed_scale``, acceleration
and jerk of ``robots/cell.toml``): no step, ever.

Session: a ``<Rob>`` packet from the controller's address with a zero ``Delay`` count (a
fresh ``RSI_ON``), or any packet once the link has been quiet for longer than an unanswered
session can live (the controller's Ethernet Timeout of ``rsi_timeout`` late answers, times
the cycle, with a margin), starts a session. Its setpoint (ASPos and external setpoints) is
the start pose, answered with a zero correction: no jump. With ``RSI_ON(#ABSOLUTE)`` each
answer's ``AK``/``EK`` is the setpoint minus that start pose. The correction limits are
those of the session: the joint range around its start pose (which the KRL program also
sets as AXISCORR at run time).

Faults (the loop halts on :attr:`RsiDriver.fault`, the trajectory ramps down): a command
that is not finite or leaves the joint range, an IPOC running backwards, a measurement
outside the joint range or farther from its setpoint than the robot can lag, a robot cycle shorter
than the one the driver is set for. Malformed, foreign and duplicate packets are dropped and
counted; ``last_drop_reason`` names the last.

Link watch: no packet for ``link_timeout_s`` (100 ms) loses the link, with a fault that
names the robot. It comes back only with a new RSI session.

Clean stop (:meth:`RsiDriver.close`): the setpoints ramp to standstill, then the answers
carry ``<Stop>1</Stop>``, the context's Stop object ends ``RSI_MOVECORR`` and the KRL
program goes on to ``RSI_OFF`` without an error on the teach pad.
"""

from __future__ import annotations

import contextlib
import logging
import math
import re
import socket
import struct
import sys
import threading
import time
from collections import deque
from collections.abc import Callable
from typing import Any

import numpy as np

from app.drivers.rsi_mapping import AxisMapping, robot_mapping
from app.drivers.rsi_xml import (
    ARM_AXES,
    MAX_DATAGRAM_BYTES,
    RobotPacket,
    RsiPacketError,
    build_sensor_answer,
    parse_robot_packet,
)
from app.drivers.setpoint_trajectory import SetpointTrajectory
from app.kinematics import CellModel
from app.scheduling.realtime import take_realtime_priority

log = logging.getLogger(__name__)

_SO_TIMESTAMPNS = 35  # Linux: kernel receive timestamps (struct timespec) as ancillary data
_TIMESPEC = struct.Struct("@ll")
_SEN_TYPE = re.compile(r"[A-Za-z0-9_]{1,32}")
_LIMIT_TOLERANCE = 1e-9  # [rad] or [m]: rounding slack on the joint-limit check
_PLAUSIBLE_MARGIN = 1.0  # [deg] or [mm]: a measurement this far past the joint range is no robot's
FOLLOWING_WINDOW_S = 0.5  # [s] at full speed: the farthest a robot's actual pose may lag its setpoint
_CYCLE_CHECK_PACKETS = 250  # check the measured cycle against cycle_s every this many packets
STOP_POLL_S = 0.01  # [s] how often a clean stop being waited for checks that the link still stands


class RsiConnectionError(RuntimeError):
    """No RSI session came up within the wait."""


def no_session_error(
    label: str, address: tuple[str, int], timeout: float, refused: str | None
) -> RsiConnectionError:
    """The error of a robot whose RSI session did not come up, with what to check (and why
    the last packet could not start one, if one came)."""
    host, port = address
    why = f" Last packet refused: {refused}." if refused else ""
    return RsiConnectionError(
        f"{label} robot: no RSI session on {host}:{port} within {timeout:g} s. Check that the KRL "
        f"program has reached RSI_ON and that the controller's RSI Ethernet config (IP_NUMBER, "
        f"PORT) names this PC and port {port}.{why}"
    )


class RsiDriver:
    """One robot behind KUKA RSI: answers its controller and takes the control loop's commands.

    Arguments are plain values so that a service can build one from its settings:
    ``robot`` ("fr", "gr") names the robot in statuses and faults; ``host``/``port`` the
    address to bind (port 0: any free port, see :attr:`address`); ``mapping`` the model ↔ RSI
    axis mapping with the acceleration and jerk limits; ``lower``/``upper``/``velocity_limit``
    the joint limits [rad]/[m], [rad/s]/[m/s] in model order; ``initial_positions`` what
    :meth:`read_positions` returns before the first packet; ``cycle_s`` the RSI cycle [s];
    ``speed_scale`` (0, 1] scales the velocity limits (commissioning in T1);
    ``rsi_timeout`` the controller's Ethernet Timeout (late answers before RSI stops);
    ``command_timeout_s`` how long a command is extrapolated before the setpoints ramp
    down for want of a newer one; ``answer_budget_s`` the answer time above which an answer
    counts as late (default half the cycle, leaving the other half to the network);
    ``realtime_priority`` > 0 asks SCHED_FIFO for the answering thread (needs CAP_SYS_NICE);
    ``robot_host``, when given, is the only controller address accepted (else the first
    packet's sender is).
    """

    #: The robot follows the setpoints some cycles late: command it from the last command.
    lags_commands = True

    def __init__(
        self,
        robot: str,
        host: str,
        port: int,
        mapping: AxisMapping,
        lower: np.ndarray,
        upper: np.ndarray,
        velocity_limit: np.ndarray,
        initial_positions: np.ndarray,
        *,
        sen_type: str = "ImFree",
        cycle_s: float = 0.004,
        speed_scale: float = 1.0,
        rsi_timeout: int = 100,
        command_timeout_s: float = 0.1,
        link_timeout_s: float = 0.1,
        answer_budget_s: float | None = None,
        latency_window: int = 2500,
        realtime_priority: int = 0,
        robot_host: str | None = None,
    ) -> None:
        if not _SEN_TYPE.fullmatch(sen_type):
            raise ValueError(f"SENTYPE {sen_type!r} must be 1-32 letters, digits or _")
        missing = [a for a in ARM_AXES if a not in mapping.axes]
        if missing:
            raise ValueError(f"the RSI mapping of {robot} lacks arm axes {missing}")
        if not 0.0 < speed_scale <= 1.0:
            raise ValueError(f"speed_scale must be in (0, 1], got {speed_scale}")
        self.robot = robot
        self.label = robot.upper()
        self.mapping = mapping
        self.sen_type = sen_type
        self.cycle_s = float(cycle_s)
        self.link_timeout_s = float(link_timeout_s)
        self.command_timeout_s = float(command_timeout_s)
        self.answer_budget_s = float(answer_budget_s if answer_budget_s is not None else cycle_s / 2)
        self.lower = np.asarray(lower, dtype=float)
        self.upper = np.asarray(upper, dtype=float)
        self._rsi_low, self._rsi_high = mapping.limits_to_rsi(self.lower, self.upper)
        self.speed_scale = float(speed_scale)
        self.max_velocity = mapping.rate_to_rsi(velocity_limit) * self.speed_scale  # [deg/s]/[mm/s]
        self.max_acceleration = np.asarray(mapping.max_acceleration, dtype=float)
        self.max_jerk = np.asarray(mapping.max_jerk, dtype=float)
        # Largest setpoint change per answer [deg] or [mm]: the velocity limit × one cycle.
        self.max_step = self.max_velocity * self.cycle_s
        # An unanswered session stops by the controller's Timeout: after this long without
        # a packet, whatever comes is a new session (margin for a slow controller).
        self.quiet_for_new_session_s = 1.5 * rsi_timeout * self.cycle_s
        self._trajectory = SetpointTrajectory(
            self.cycle_s,
            self.max_velocity,
            self.max_acceleration,
            self.max_jerk,
            self._rsi_low,
            self._rsi_high,
        )
        self._realtime_priority = realtime_priority
        self.robot_host = robot_host  # when set, only this controller address may start a session
        self._external = mapping.external_axes

        self._socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._kernel_timestamps = False
        if sys.platform == "linux":
            with contextlib.suppress(OSError):
                self._socket.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMPNS, 1)
                self._kernel_timestamps = True
        try:
            self._socket.bind((host, port))
        except OSError:
            self._socket.close()
            raise
        self.address: tuple[str, int] = self._socket.getsockname()

        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._connected_event = threading.Event()
        self._stopped_cleanly = threading.Event()
        self._thread: threading.Thread | None = None
        # Session (written by the answering thread; the loop reads copies).
        self._session_address: tuple[str, int] | None = None
        self._start = np.zeros(mapping.dof)  # RSI start pose [deg]/[mm]
        self._correction = np.zeros(mapping.dof)  # last correction sent [deg]/[mm]
        self._measured = mapping.to_rsi(initial_positions)  # AIPos/EIPos [deg]/[mm]
        self._last_rx = 0.0  # time.monotonic() of the last packet heard from a controller
        self._started_at = time.monotonic()
        self._last_ipoc: int | None = None
        # Commands (written by the control loop under the lock), in RSI units.
        self._command_position: np.ndarray | None = None  # [deg]/[mm]
        self._command_velocity = np.zeros(mapping.dof)  # [deg/s]/[mm/s]
        self._command_time = 0.0  # time.monotonic() of the command
        self._holding = True
        self._stop_requested = False  # a clean stop: ramp down, then answer Stop
        self._fault: str | None = f"{self.label} robot not connected (waiting for its first RSI packet)"
        # Link watch.
        self.packets = 0
        self.answers = 0
        self.sessions = 0
        self.dropped_malformed = 0
        self.dropped_foreign = 0
        self.dropped_duplicate = 0
        self.ignored_old_session = 0
        self.send_errors = 0
        self.late_answers = 0
        self.stop_answers = 0  # answers carrying Stop=1
        self.max_consecutive_late = 0
        self._consecutive_late = 0
        self.robot_delay = 0
        self.ipoc: int | None = None
        self.last_drop_reason: str | None = None
        self.session_refused: str | None = None  # why the last packet could not start a session
        self._refusal_logged = -math.inf  # time.monotonic() of the last log line of a refusal
        self._answer_ns: deque[int] = deque(maxlen=latency_window)
        self._intervals_ns: deque[int] = deque(maxlen=500)
        self._previous_rx_ns: int | None = None
        self.realtime = False
        #: Called in the answering thread after each answer is sent (and its bookkeeping done).
        self.after_answer: Callable[[], None] | None = None

    # -- lifetime ------------------------------------------------------------------------
    def start(self) -> RsiDriver:
        """Start the answering thread (returns the driver, for chaining)."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._serve, name=f"rsi-{self.robot}", daemon=True)
            self._thread.start()
        return self

    def close(self, clean_stop_timeout_s: float = 2.0) -> bool:
        """Stop cleanly, then release the port: True if the robot was told to stop.

        With a session up, the setpoints ramp to standstill and the answers then carry
        ``<Stop>1</Stop>``, which ends the KRL program's ``RSI_MOVECORR``; at most
        ``clean_stop_timeout_s`` [s] is spent on it. Without one (or past the wait) the
        controller stops RSI by its Timeout.
        """
        stopped = self.stop_cleanly(clean_stop_timeout_s) if self._thread is not None else False
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
        self._socket.close()  # a thread still in its receive wakes up and ends
        if self._thread is not None:
            self._thread.join(timeout=1.0)
        return stopped

    def stop_cleanly(self, timeout_s: float = 2.0) -> bool:
        """Ramp to standstill and answer Stop; True once a Stop answer went out in ``timeout_s``.

        A link lost meanwhile (no packet for ``link_timeout_s``) ends the wait at once: with
        no packet to answer, no Stop can go out, and the controller stops RSI by its Timeout.
        """
        if self._session_address is None:
            return False
        with self._lock:
            self._stop_requested = True
            self._holding = True
        deadline = time.monotonic() + timeout_s
        while not self._stopped_cleanly.wait(STOP_POLL_S):
            if self._session_address is None or time.monotonic() >= deadline:
                return self._stopped_cleanly.is_set()
        return True

    def __enter__(self) -> RsiDriver:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    def wait_ready(self, timeout: float) -> str | None:
        """Wait for an RSI session; None once one is up, else what to check."""
        try:
            self.wait_connected(timeout)
        except RsiConnectionError as error:
            return str(error)
        return None

    def wait_connected(self, timeout: float = 5.0) -> None:
        """Wait for an RSI session; raises :class:`RsiConnectionError` with what to check."""
        if not self._connected_event.wait(timeout):
            raise no_session_error(self.label, self.address, timeout, self.session_refused)

    # -- RobotDriver ---------------------------------------------------------------------
    def read_positions(self) -> np.ndarray:
        """Measured joint positions [rad]/[m] (the last AIPos/EIPos; a copy)."""
        return self.mapping.to_model(self._measured)

    def command_positions(self, q: np.ndarray, velocity: np.ndarray | None = None) -> None:
        """Make ``q`` [rad]/[m], moving at ``velocity`` [rad/s]/[m/s], the trajectory's target.

        Without ``velocity`` the target is a point to reach and stay at. A moving command is
        extrapolated for at most ``command_timeout_s``; with no newer one by then the
        setpoints ramp down. A command that is not finite or leaves the joint limits is
        refused: a fault, and the setpoints ramp down.
        """
        q = np.asarray(q, dtype=float)
        dof = self.mapping.dof
        if q.shape != (dof,) or not np.isfinite(q).all():
            self._refuse(f"{self.label} command refused: not {dof} finite joint positions")
            return
        if velocity is not None:
            velocity = np.asarray(velocity, dtype=float)
            if velocity.shape != (dof,) or not np.isfinite(velocity).all():
                self._refuse(f"{self.label} command refused: not {dof} finite joint velocities")
                return
        outside = (q < self.lower - _LIMIT_TOLERANCE) | (q > self.upper + _LIMIT_TOLERANCE)
        if outside.any():
            axis = self.mapping.axes[int(np.argmax(outside))]
            self._refuse(f"{self.label} command refused: {axis} outside the joint limits")
            return
        position = self.mapping.to_rsi(q)
        now = time.monotonic()
        with self._lock:
            if self._session_address is None or self._fault is not None or self._stop_requested:
                return  # no session, or a fault latched: keep ramping down / resting
            rate = (
                np.zeros(dof)
                if velocity is None
                else (self.mapping.sign * velocity * self.mapping.unit_scale)
            )
            self._command_position = position
            self._command_velocity = np.clip(rate, -self.max_velocity, self.max_velocity)
            self._command_time = now
            self._holding = False

    def hold(self) -> None:
        """Ramp the setpoints to standstill (within the limits) and stay there."""
        with self._lock:
            self._holding = True

    # -- faults and status ---------------------------------------------------------------
    @property
    def fault(self) -> str | None:
        """Why the loop must halt for this robot (None when the link is up and commands valid)."""
        return self._fault

    @property
    def halt_reason(self) -> str | None:
        """The same as :attr:`fault`, under the name the loop's supervisor uses."""
        return self._fault

    @property
    def connected(self) -> bool:
        """Whether an RSI session is up."""
        return self._session_address is not None

    def clear_fault(self) -> bool:
        """Clear a fault of a live session (the setpoints stay at rest); False while the link is down."""
        with self._lock:
            if self._session_address is None or self._stop_requested:
                return False
            self._fault = None
            self._holding = True
            return True

    def link_status(self) -> dict:
        """The link's figures: the state's ``links`` entry of this robot."""
        answers = np.array(list(self._answer_ns), dtype=float) / 1e6
        intervals = np.array(list(self._intervals_ns), dtype=float) / 1e6
        session = self._session_address
        return {
            "driver": "rsi",
            "robot": self.robot,
            "connected": session is not None,
            "robot_address": f"{session[0]}:{session[1]}" if session else None,
            "listen": f"{self.address[0]}:{self.address[1]}",
            "cycle_ms": float(np.median(intervals)) if intervals.size else None,
            "ipoc": self.ipoc,
            "robot_delay": self.robot_delay,
            "late_answers": self.late_answers,
            "max_consecutive_late": self.max_consecutive_late,
            "answer_p50_ms": float(np.percentile(answers, 50)) if answers.size else None,
            "answer_p99_ms": float(np.percentile(answers, 99)) if answers.size else None,
            "answer_max_ms": float(answers.max()) if answers.size else None,
            "answer_budget_ms": self.answer_budget_s * 1e3,
            "packets": self.packets,
            "answers": self.answers,
            "sessions": self.sessions,
            "dropped_malformed": self.dropped_malformed,
            "dropped_foreign": self.dropped_foreign,
            "dropped_duplicate": self.dropped_duplicate,
            "ignored_old_session": self.ignored_old_session,
            "session_refused": self.session_refused,
            "send_errors": self.send_errors,
            "last_drop_reason": self.last_drop_reason,
            "holding": self._holding,
            "at_rest": self._trajectory.at_rest,
            "stopping": self._stop_requested,
            "stop_answers": self.stop_answers,
            "speed_scale": self.speed_scale,
            "trajectory_errors": self._trajectory.errors,
            "trajectory_unsynchronised": self._trajectory.unsynchronised,
            "fault": self._fault,
            "kernel_timestamps": self._kernel_timestamps,
            "realtime": self.realtime,
        }

    def correction(self) -> np.ndarray:
        """The last correction sent [deg]/[mm], in model joint order (a copy)."""
        return self._correction.copy()

    def start_pose(self) -> np.ndarray:
        """The session's start pose [deg]/[mm], in model joint order (a copy)."""
        return self._start.copy()

    # -- the answering thread ------------------------------------------------------------
    def _refuse(self, reason: str) -> None:
        with self._lock:
            if self._fault is None:
                self._fault = reason
            self._holding = True

    def _serve(self) -> None:
        try:
            self._answer_packets()
            self._trajectory.release()  # closed: nothing samples it any more
        except BaseException as error:
            with self._lock:  # never silently: the loop sees the fault and halts
                self._session_address = None
                self._holding = True
                self._fault = f"{self.label} RSI answering stopped: {error!r}"
            self._connected_event.clear()
            raise

    def _answer_packets(self) -> None:
        if self._realtime_priority > 0:
            self.realtime = take_realtime_priority(self._realtime_priority) is None
        sock = self._socket
        ancillary = socket.CMSG_SPACE(_TIMESPEC.size) if self._kernel_timestamps else 0
        while not self._stop.is_set():
            if self._session_address is not None:
                remaining = self._last_rx + self.link_timeout_s - time.monotonic()
                if remaining <= 0.0:
                    self._lose_link()
                    continue
                sock.settimeout(remaining)
            else:
                sock.settimeout(0.05)
            try:
                data, ancdata, flags, sender = sock.recvmsg(MAX_DATAGRAM_BYTES + 1, ancillary)
            except TimeoutError:
                continue
            except OSError:
                if self._stop.is_set():
                    return
                raise
            rx_ns = self._receive_time(ancdata)
            try:
                self._handle(data, flags, sender, rx_ns)
            except OSError as error:  # the answer could not be sent (e.g. network down)
                self.send_errors += 1
                self.last_drop_reason = f"send failed: {error}"

    def _receive_time(self, ancdata: list) -> int:
        for level, kind, payload in ancdata:
            if level == socket.SOL_SOCKET and kind == _SO_TIMESTAMPNS and len(payload) >= _TIMESPEC.size:
                seconds, nanoseconds = _TIMESPEC.unpack_from(payload)
                return seconds * 1_000_000_000 + nanoseconds
        return time.time_ns()

    def _handle(self, data: bytes, flags: int, sender: tuple[str, int], rx_ns: int) -> None:
        session = self._session_address
        if (session is not None and sender != session) or (
            self.robot_host is not None and sender[0] != self.robot_host
        ):
            self.dropped_foreign += 1
            return
        if flags & socket.MSG_TRUNC or len(data) > MAX_DATAGRAM_BYTES:
            self._drop(f"datagram over {MAX_DATAGRAM_BYTES} bytes")
            return
        try:
            packet = parse_robot_packet(data, self._external)
        except RsiPacketError as error:
            self._drop(str(error))
            return
        now = time.monotonic()
        ipoc = packet.ipoc_value
        if session is None:
            refusal = self._session_refusal(packet, now)
            self._last_rx = now
            if refusal is not None:
                self.ignored_old_session += 1
                if now - self._refusal_logged >= 1.0:  # a log line a second at most
                    self._refusal_logged = now
                    log.warning(
                        "%s robot: a packet from %s:%d cannot start an RSI session: %s",
                        self.label,
                        sender[0],
                        sender[1],
                        refusal,
                    )
                self.session_refused = refusal
                return
            self._begin_session(sender, packet.setpoint)
            setpoint = self._trajectory.position
        else:
            if self._last_ipoc is not None and ipoc <= self._last_ipoc:
                if ipoc == self._last_ipoc:
                    self.dropped_duplicate += 1  # a repeat, not malformed: counted apart
                    self.last_drop_reason = f"duplicate IPOC {packet.ipoc}"
                else:
                    self._drop(f"IPOC ran backwards from {self._last_ipoc} to {ipoc}")
                    self._refuse(f"{self.label} RSI IPOC ran backwards ({self._last_ipoc} to {ipoc})")
                return
            measured = self.mapping.from_axis_values(packet.actual)
            implausible = self._implausible(measured, self.mapping.from_axis_values(packet.setpoint))
            if implausible is not None:
                self._drop(implausible)
                self._refuse(f"{self.label} {implausible}")
                measured = self._measured  # not taken as data
            setpoint = self._next_setpoint(now)
            self._measured = measured
        correction = setpoint - self._start
        self._correction = correction
        stop = self._stop_requested and self._trajectory.at_rest
        answer = build_sensor_answer(
            self.sen_type, packet.ipoc, self.mapping.values_by_axis(correction), stop=stop
        )
        self._socket.sendto(answer, sender)
        self._account(rx_ns, time.time_ns())
        if stop:
            self.stop_answers += 1
            self._stopped_cleanly.set()
        self._last_ipoc = ipoc
        self.ipoc = ipoc
        self.robot_delay = packet.delay
        self.packets += 1
        self._last_rx = now
        if self.packets % _CYCLE_CHECK_PACKETS in (0, _CYCLE_CHECK_PACKETS // 5):
            self._check_cycle()
        if self.after_answer is not None:
            self.after_answer()

    def _next_setpoint(self, now: float) -> np.ndarray:
        """The trajectory's next sample: one cycle on. One per packet with a newer IPOC,
        whenever it arrives: the controller takes each answer as the interpolation point of
        its next cycle, so a burst or a gap of packets never adds a step beyond the limits."""
        with self._lock:
            stopping = self._holding or self._fault is not None or self._stop_requested
            position, velocity, since = self._command_position, self._command_velocity, self._command_time
        age = now - since
        if stopping or position is None or (age > self.command_timeout_s and velocity.any()):
            return self._trajectory.stop()
        # The reference: the command extrapolated at its velocity to now.
        return self._trajectory.track(position + velocity * age, velocity)

    def _session_refusal(self, packet: RobotPacket, now: float) -> str | None:
        """Why ``packet`` cannot start a session, or None if it can."""
        start = self.mapping.from_axis_values(packet.setpoint)
        outside = (start < self._rsi_low - _PLAUSIBLE_MARGIN) | (start > self._rsi_high + _PLAUSIBLE_MARGIN)
        if outside.any():
            i = int(np.argmax(outside))
            return (
                f"start pose {self.mapping.axes[i]} = {start[i]:g} is outside the joint range "
                f"[{self._rsi_low[i]:g}, {self._rsi_high[i]:g}]"
            )
        if packet.delay == 0:
            return None
        quiet = now - max(self._last_rx, self._started_at)
        if quiet >= self.quiet_for_new_session_s:
            return None
        # A session that began before us (or before a loss) may still be running: a zero answer
        # would jump to its old start pose. It cannot outlive its Timeout unanswered.
        return (
            f"Delay {packet.delay} within {self.quiet_for_new_session_s:.2g} s of the last packet: "
            f"maybe the last session's; waiting for a fresh RSI_ON or a quiet link"
        )

    def _implausible(self, measured: np.ndarray, setpoint: np.ndarray) -> str | None:
        """Why a packet's actual pose (AIPos) or setpoint (ASPos) cannot be the robot's, or None.

        Both must lie in the joint range, and the actual pose within the following window of
        the setpoint (the distance of :data:`FOLLOWING_WINDOW_S` at full speed): a robot
        farther behind its own setpoint than that is no robot the driver can steer. (A jump
        between two packets is no test: after late answers the controller's setpoint
        catches up by several cycles at once, and its actual pose with it.)
        """
        margin = _PLAUSIBLE_MARGIN
        for what, values in (("", measured), ("setpoint ", setpoint)):
            outside = (values < self._rsi_low - margin) | (values > self._rsi_high + margin)
            if outside.any():
                i = int(np.argmax(outside))
                return (
                    f"implausible measurement: {what}{self.mapping.axes[i]} = {values[i]:g} is "
                    f"outside the joint range [{self._rsi_low[i]:g}, {self._rsi_high[i]:g}]"
                )
        window = self.max_velocity / self.speed_scale * FOLLOWING_WINDOW_S + margin
        behind = np.abs(measured - setpoint) > window
        if behind.any():
            i = int(np.argmax(behind))
            return (
                f"implausible measurement: {self.mapping.axes[i]} is {measured[i] - setpoint[i]:+g} "
                f"from its setpoint, more than {window[i]:g} in {FOLLOWING_WINDOW_S:g} s at full speed"
            )
        return None

    def _begin_session(self, sender: tuple[str, int], setpoint: dict[str, float]) -> None:
        start = self.mapping.from_axis_values(setpoint)
        with self._lock:
            self._start = start
            self._trajectory.reset(start)
            self._correction = np.zeros(self.mapping.dof)
            self._command_position = None
            self._command_velocity = np.zeros(self.mapping.dof)
            self._holding = True
            self._fault = None
            self._session_address = sender
        self._measured = start.copy()
        self._previous_rx_ns = None
        self._last_ipoc = None
        self.session_refused = None
        self._last_rx = time.monotonic()
        self.sessions += 1
        self._connected_event.set()

    def _check_cycle(self) -> None:
        """Fault when the robot's cycle is clearly shorter than the one the trajectory assumes."""
        intervals = list(self._intervals_ns)
        if len(intervals) < _CYCLE_CHECK_PACKETS // 10:
            return
        measured_s = float(np.median(intervals)) / 1e9
        if measured_s < 0.75 * self.cycle_s:
            with self._lock:
                if self._fault is None:
                    self._fault = (
                        f"{self.label} RSI cycle is {measured_s * 1e3:.1f} ms but the driver is "
                        f"set for {self.cycle_s * 1e3:g} ms (its speed limit would be exceeded)"
                    )
                self._holding = True

    def _lose_link(self) -> None:
        with self._lock:
            self._session_address = None
            self._holding = True
            self._command_position = None
            self._fault = (
                f"{self.label} robot link lost: no RSI packet for {self.link_timeout_s * 1e3:.0f} ms"
            )
        self._connected_event.clear()

    def _drop(self, reason: str) -> None:
        self.dropped_malformed += 1
        self.last_drop_reason = reason

    def _account(self, rx_ns: int, tx_ns: int) -> None:
        answer_ns = max(tx_ns - rx_ns, 0)
        self._answer_ns.append(answer_ns)
        self.answers += 1
        if answer_ns > self.answer_budget_s * 1e9:
            self.late_answers += 1
            self._consecutive_late += 1
            self.max_consecutive_late = max(self.max_consecutive_late, self._consecutive_late)
        else:
            self._consecutive_late = 0
        if self._previous_rx_ns is not None:
            self._intervals_ns.append(rx_ns - self._previous_rx_ns)
        self._previous_rx_ns = rx_ns


def build_rsi_driver(
    cell: CellModel,
    robot: str,
    host: str,
    port: int,
    *,
    sen_type: str = "ImFree",
    cycle_s: float = 0.004,
    **options: Any,
) -> RsiDriver:
    """The (not started) RSI driver of ``robot`` ("fr" or "gr") with the cell's mapping and limits.

    Before its first packet it reports the cell's ready (FR) or home (GR) pose; ``options``
    go to :class:`RsiDriver`.
    """
    index = cell.fr if robot == "fr" else cell.gr
    return RsiDriver(
        robot,
        host,
        port,
        robot_mapping(cell, robot),
        index.lower,
        index.upper,
        index.velocity_limit,
        cell.neutral()[index.q_slice],
        sen_type=sen_type,
        cycle_s=cycle_s,
        **options,
    )
