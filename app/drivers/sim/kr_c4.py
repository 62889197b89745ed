"""A robot-side RSI simulator: pretends to be a KR C4 running ``RSI_ON(#ABSOLUTE)``.

For rehearsals without a robot and for the tests of the drivers. On its own clock, every
cycle, it sends a ``<Rob>`` datagram to the driver's address and waits for the ``<Sen>``
answer until the next cycle (KUKA.RobotSensorInterface: an answer whose IPOC is not the
current cycle's counts as late). What it does with the answers follows the controller:

- the corrections ``AK``/``EK`` are offsets from the start pose, clamped to the AXISCORR
  limits; AXISCORRMON stops RSI when a correction exceeds its maximum;
- each answer is the next interpolation point: the setpoint (ASPos) is start + correction;
- it monitors the setpoints as a KR C4 monitors its axes: a setpoint speed beyond an axis's
  speed limit, or a setpoint acceleration (second difference over three cycles) beyond its
  acceleration limit, stops RSI with the axis and the value, so that a staircase or a jump
  of the sensor's setpoints shows in a test. Windows that hold a late cycle are not judged
  (HOLDON repeats the last correction there: the sensor did not send that step);
- a late answer keeps the last correction (HOLDON=1) and raises the ``Delay`` count; at
  ``timeout`` late answers RSI stops ("RSI execution error - RSI stopped");
- ``<Stop>1</Stop>`` in an answer ends RSI_MOVECORR cleanly (the context's Stop object);
- the actual position (AIPos) follows the setpoint ``lag_cycles`` cycles late, as the axes'
  position control does.
"""

from __future__ import annotations

import itertools
import select
import socket
import threading
import time
from collections import OrderedDict, deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from app.drivers.rsi_xml import (
    ARM_AXES,
    EXTERNAL_AXES,
    MAX_DATAGRAM_BYTES,
    RsiPacketError,
    build_robot_packet,
    parse_sensor_answer,
)

#: KR 16-2 axis speeds [deg/s] (KUKA data sheet), and a gantry axis speed [mm/s].
KR16_SPEEDS_DEG_S = (156.0, 156.0, 156.0, 330.0, 330.0, 615.0)
GANTRY_SPEED_MM_S = 600.0


@dataclass(frozen=True)
class CycleRecord:
    """One RSI cycle as the simulated controller saw it."""

    ipoc: int
    on_time: bool  # an answer with this cycle's IPOC came back before the next cycle
    correction: tuple[float, ...]  # applied correction [deg]/[mm], axis order of ``axes``
    setpoint: tuple[float, ...]  # ASPos/ESPos sent in this cycle [deg]/[mm]


@dataclass
class LinkWindow:
    """What the simulated controller saw of one link since :meth:`RsiRobotSimulator.start_window`.

    ``answer_ns`` holds, for each packet answered at all, the time from its send to the
    arrival of its first answer [ns], late answers included (an answer that arrives after
    the next cycle's packet was sent is still timed against its own packet's send).
    """

    cycles: int = 0  # packets sent
    late: int = 0  # cycles without an answer in time, missed cycles included (the Delay count)
    missed: int = 0  # cycles the simulator itself was too starved to send
    max_consecutive_late: int = 0
    answer_ns: list[int] = field(default_factory=list)
    _run: int = 0

    def count(self, on_time: bool, cycles: int = 1) -> None:
        """Count ``cycles`` cycles answered in time or not."""
        if on_time:
            self._run = 0
            return
        self.late += cycles
        self._run += cycles
        self.max_consecutive_late = max(self.max_consecutive_late, self._run)


class RsiRobotSimulator:
    """A simulated KUKA controller sending RSI packets to one driver.

    ``start`` maps A1..A6 and any external axes to the start pose [deg]/[mm];
    ``corr_min``/``corr_max`` (AXISCORR), ``speed_limit`` [deg/s]/[mm/s] and
    ``acceleration_limit`` [deg/s²]/[mm/s²] map the same axes; missing entries mean no
    limit (no monitoring). ``monitor_max`` (AXISCORRMON) maps axes to the largest
    correction magnitude before RSI stops; ``monitor_tolerance`` is the share by which a
    setpoint may exceed the speed and acceleration limits (rounding of the datagrams).
    """

    def __init__(
        self,
        driver_address: tuple[str, int],
        start: dict[str, float],
        *,
        cycle_s: float = 0.004,
        ipoc_start: int = 0,
        timeout: int = 100,
        sen_type: str = "ImFree",
        corr_min: dict[str, float] | None = None,
        corr_max: dict[str, float] | None = None,
        speed_limit: dict[str, float] | None = None,
        acceleration_limit: dict[str, float] | None = None,
        monitor_max: dict[str, float] | None = None,
        monitor_tolerance: float = 0.02,
        lag_cycles: int = 3,
        host: str = "127.0.0.1",
        history: int = 200_000,
    ) -> None:
        self.axes = tuple(a for a in ARM_AXES + EXTERNAL_AXES if a in start)
        if not set(ARM_AXES) <= set(self.axes):
            raise ValueError("the start pose needs A1..A6")
        self.external_axes = tuple(a for a in self.axes if a.startswith("E"))
        self.driver_address = driver_address
        self.cycle_s = float(cycle_s)
        self.ipoc_step = max(round(self.cycle_s * 1000), 1)  # the IPOC counts milliseconds
        self.ipoc_start = int(ipoc_start)
        self.timeout = int(timeout)
        self.sen_type = sen_type
        self.start_pose = np.array([start[a] for a in self.axes], dtype=float)

        def per_axis(values: dict[str, float] | None, default: float) -> np.ndarray:
            values = values or {}
            return np.array([values.get(a, default) for a in self.axes], dtype=float)

        self.corr_min = per_axis(corr_min, -np.inf)
        self.corr_max = per_axis(corr_max, np.inf)
        self.speed_limit = per_axis(speed_limit, np.inf)
        self.acceleration_limit = per_axis(acceleration_limit, np.inf)
        self.monitor_tolerance = float(monitor_tolerance)
        self.monitor_max = per_axis(monitor_max, np.inf)
        self.lag_cycles = max(int(lag_cycles), 0)

        self._socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._socket.bind((host, 0))
        self.address: tuple[str, int] = self._socket.getsockname()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.stopped = threading.Event()
        self.history: deque[CycleRecord] = deque(maxlen=history)
        self.cycles = 0
        self.late_answers = 0  # the Delay count
        self.max_consecutive_late = 0
        self.refused_answers = 0  # malformed, wrong SENTYPE or from another address
        self.stale_answers = 0  # answers with an older IPOC (they came too late)
        self.missed_cycles = 0  # cycles this process was too starved to send (counted late)
        self.stop_reason: str | None = None  # why RSI stopped with an error (None: running, or clean)
        self.clean_stop = False  # the sensor's Stop flag ended RSI_MOVECORR
        self.max_setpoint_speed = np.zeros(len(self.axes))  # [deg/s]/[mm/s] judged windows
        self.max_setpoint_acceleration = np.zeros(len(self.axes))  # [deg/s²]/[mm/s²]
        self.round_trip_ns: deque[int] = deque(maxlen=history)  # send to on-time answer
        self.window: LinkWindow | None = None
        self.window_start_cycle = 0  # len(history) when the window started
        self._unanswered: OrderedDict[str, int] = OrderedDict()  # IPOC text -> send time [ns]
        self._correction = np.zeros(len(self.axes))
        self._setpoint = self.start_pose.copy()

    # -- lifetime ------------------------------------------------------------------------
    def start(self) -> RsiRobotSimulator:
        """Start sending (RSI_ON); returns the simulator."""
        self._thread = threading.Thread(target=self._run, name="rsi-robot", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop sending (as if the controller's program stopped) and release the socket."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self._socket.close()

    def __enter__(self) -> RsiRobotSimulator:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def send_raw(self, datagram: bytes) -> None:
        """Send ``datagram`` from the simulator's address to the driver (tests of bad input)."""
        self._socket.sendto(datagram, self.driver_address)

    def start_window(self) -> LinkWindow:
        """Count the link's figures afresh from now on (in :attr:`window`)."""
        self.window = LinkWindow()
        self.window_start_cycle = len(self.history)
        return self.window

    def window_records(self) -> list[CycleRecord]:
        """The cycles recorded since :meth:`start_window` (all of them before one)."""
        return list(self.history)[self.window_start_cycle :]

    # -- state ---------------------------------------------------------------------------
    def setpoint(self) -> dict[str, float]:
        """The setpoint now [deg]/[mm] by axis."""
        return {a: float(v) for a, v in zip(self.axes, self._setpoint, strict=True)}

    def correction(self) -> dict[str, float]:
        """The applied correction now [deg]/[mm] by axis."""
        return {a: float(v) for a, v in zip(self.axes, self._correction, strict=True)}

    # -- the controller's cycle ----------------------------------------------------------
    def _run(self) -> None:
        try:
            self._cycle_loop()
        finally:
            self.stopped.set()

    def _cycle_loop(self) -> None:
        lagging: deque[np.ndarray] = deque(
            [self._setpoint.copy()] * (self.lag_cycles + 1), maxlen=self.lag_cycles + 1
        )
        judged: deque[np.ndarray] = deque(maxlen=3)  # setpoints of consecutive on-time cycles
        next_cycle = time.perf_counter()
        consecutive_late = 0
        k = 0
        while not self._stop.is_set():
            ipoc = self.ipoc_start + k * self.ipoc_step
            setpoint = self._setpoint.copy()
            actual = lagging[0]
            packet = build_robot_packet(
                ipoc,
                dict(zip(self.axes, actual, strict=True)),
                dict(zip(self.axes, setpoint, strict=True)),
                self.late_answers,
            )
            try:
                self._socket.sendto(packet, self.driver_address)
            except OSError:
                if self._stop.is_set():
                    return
                raise
            sent_ns = time.perf_counter_ns()
            self._unanswered[str(ipoc)] = sent_ns
            while len(self._unanswered) > 64:  # an answer older than 64 cycles is not timed
                self._unanswered.popitem(last=False)
            window = self.window
            next_cycle += self.cycle_s
            answer = self._await_answer(str(ipoc), next_cycle, sent_ns)
            self.cycles += 1
            if window is not None:
                window.cycles += 1
                window.count(answer is not None)
            stop_flag = False
            if answer is None:
                self.late_answers += 1
                consecutive_late += 1
                self.max_consecutive_late = max(self.max_consecutive_late, consecutive_late)
                judged.clear()
            else:
                consecutive_late = 0
                corrections, stop_flag = answer
                self._correction = np.clip(corrections, self.corr_min, self.corr_max)
            self.history.append(
                CycleRecord(ipoc, answer is not None, tuple(self._correction), tuple(setpoint))
            )
            if self.late_answers >= self.timeout:
                self._halt(
                    f"RSI execution error - RSI stopped: {self.late_answers} late answers "
                    f"(Ethernet Timeout {self.timeout})"
                )
                return
            over = np.abs(self._correction) > self.monitor_max
            if over.any():
                axis = self.axes[int(np.argmax(over))]
                self._halt(f"RSI stopped by AXISCORRMON: {axis} correction beyond its maximum")
                return
            # The answer is the next interpolation point.
            self._setpoint = self.start_pose + self._correction
            lagging.append(self._setpoint.copy())
            if answer is not None:
                judged.append(self._setpoint.copy())
                reason = self._monitor(judged)
                if reason is not None:
                    self._halt(reason)
                    return
            if stop_flag:
                self.clean_stop = True
                print("rsi-robot: RSI_MOVECORR ended by the sensor's Stop; RSI_OFF", flush=True)
                return
            k += 1
            behind = time.perf_counter() - next_cycle
            if behind > self.cycle_s:
                # This process was starved. A controller's cycles go on regardless, each one
                # unanswered: count them late and let the IPOC advance with the time.
                missed = int(behind / self.cycle_s)
                self.late_answers += missed
                self.missed_cycles += missed
                if window is not None:
                    window.missed += missed
                    window.count(False, missed)
                consecutive_late += missed
                self.max_consecutive_late = max(self.max_consecutive_late, consecutive_late)
                judged.clear()
                k += missed
                next_cycle += missed * self.cycle_s
                if self.late_answers >= self.timeout:
                    self._halt(
                        f"RSI execution error - RSI stopped: {self.late_answers} late answers "
                        f"(Ethernet Timeout {self.timeout})"
                    )
                    return

    def _monitor(self, judged: deque[np.ndarray]) -> str | None:
        """The speed and acceleration monitoring of consecutive on-time setpoints."""
        if len(judged) < 2:
            return None
        dt = self.cycle_s
        slack = 1.0 + self.monitor_tolerance
        speed = np.abs(judged[-1] - judged[-2]) / dt
        self.max_setpoint_speed = np.maximum(self.max_setpoint_speed, speed)
        fast = speed > self.speed_limit * slack + 1e-3
        if fast.any():
            i = int(np.argmax(fast))
            return (
                f"RSI stopped by velocity monitoring: {self.axes[i]} setpoint speed "
                f"{speed[i]:.1f}/s beyond its limit {self.speed_limit[i]:g}/s"
            )
        if len(judged) < 3:
            return None
        acceleration = np.abs(judged[-1] - 2.0 * judged[-2] + judged[-3]) / dt**2
        self.max_setpoint_acceleration = np.maximum(self.max_setpoint_acceleration, acceleration)
        # 1e-6 of rounding in the datagrams is up to 2e-6 / dt² of apparent acceleration.
        hard = acceleration > self.acceleration_limit * slack + 2e-6 / dt**2
        if hard.any():
            i = int(np.argmax(hard))
            return (
                f"RSI stopped by acceleration monitoring: {self.axes[i]} setpoint acceleration "
                f"{acceleration[i]:.0f}/s² beyond its limit {self.acceleration_limit[i]:g}/s²"
            )
        return None

    def _await_answer(self, ipoc: str, deadline: float, sent_ns: int) -> tuple[np.ndarray, bool] | None:
        """The corrections and Stop flag of the answer to ``ipoc`` if it comes before ``deadline``."""
        answer = None
        while True:
            remaining = deadline - time.perf_counter()
            if remaining <= 0.0:
                return answer
            readable, _, _ = select.select([self._socket], [], [], remaining)
            if not readable:
                return answer
            try:
                data, sender = self._socket.recvfrom(MAX_DATAGRAM_BYTES + 1)
            except OSError:
                return answer
            if sender != self.driver_address:
                self.refused_answers += 1
                continue
            try:
                sen = parse_sensor_answer(data, self.external_axes)
            except RsiPacketError:
                self.refused_answers += 1
                continue
            if sen.sen_type != self.sen_type:
                self.refused_answers += 1
                continue
            arrived_ns = time.perf_counter_ns()
            packet_sent_ns = self._unanswered.pop(sen.ipoc, None)
            window = self.window
            if packet_sent_ns is not None and window is not None:
                window.answer_ns.append(arrived_ns - packet_sent_ns)
            if sen.ipoc != ipoc:
                self.stale_answers += 1
                continue
            if answer is None:
                self.round_trip_ns.append(arrived_ns - sent_ns)
            answer = np.array([sen.corrections[a] for a in self.axes], dtype=float), sen.stop

    def _halt(self, reason: str) -> None:
        self.stop_reason = reason
        self.stopped.set()
        print(f"rsi-robot: {reason}", flush=True)


def setpoint_figures(records: list[CycleRecord], axes: tuple[str, ...], cycle_s: float) -> dict:
    """The smoothness of the setpoints a controller executed, per axis kind.

    Judged over runs of consecutive cycles answered on time (a late cycle repeats the last
    correction: no step of the sensor's): ``setpoint_accel_max`` of the arm axes [deg/s²]
    and the external axes [mm/s²], ``setpoint_jerk_p99`` likewise [/s³], and
    ``stalled_cycles``: cycles in motion where an axis's step is under a quarter of both of
    its neighbours' steps, which go the same way (a staircase's pauses); ``setpoint_path_mm``: the
    external axes' path, summed over the axes [mm].
    """
    step_ms = round(cycle_s * 1000)
    points = np.array([r.setpoint for r in records], dtype=float) if records else np.zeros((0, len(axes)))
    on_time = np.array([r.on_time for r in records], dtype=bool)
    ipoc = np.array([r.ipoc for r in records], dtype=object)
    contiguous = np.array([b - a == step_ms for a, b in itertools.pairwise(ipoc)], dtype=bool)
    # Step k (record k to k+1) applies answer k to a setpoint that answer k-1 made: both on
    # time and a cycle apart, or the step is HOLDON's catching up, not the sensor's.
    if len(records) > 1:
        previous_fresh = np.r_[False, on_time[:-2] & contiguous[:-1]]
        judged_step = contiguous & on_time[:-1] & previous_fresh
    else:
        judged_step = np.zeros(0, bool)
    steps = np.diff(points, axis=0) if len(records) > 1 else np.zeros((0, len(axes)))
    accel = np.diff(steps, axis=0) / cycle_s**2
    accel_ok = judged_step[:-1] & judged_step[1:] if steps.shape[0] > 1 else np.zeros(0, bool)
    jerk = np.diff(accel, axis=0) / cycle_s
    jerk_ok = accel_ok[:-1] & accel_ok[1:] if accel.shape[0] > 1 else np.zeros(0, bool)
    figures: dict[str, float | int | None] = {}
    for kind, unit in (("A", "deg"), ("E", "mm")):
        columns = [i for i, a in enumerate(axes) if a.startswith(kind)]
        if not columns:
            continue
        a = np.abs(accel[accel_ok][:, columns]) if accel_ok.any() else np.zeros((0, len(columns)))
        j = np.abs(jerk[jerk_ok][:, columns]) if jerk_ok.any() else np.zeros((0, len(columns)))
        figures[f"setpoint_accel_max_{unit}_s2"] = float(a.max()) if a.size else None
        jerk_p99 = float(np.percentile(j.max(axis=1), 99)) if j.size else None
        figures[f"setpoint_jerk_p99_{unit}_s3"] = jerk_p99
    # Stalls: on some axis, a judged step far under both its neighbours, which move the same
    # way (a staircase's pause; a smooth reversal passes through zero between opposite steps).
    stalled = 0
    for k in range(1, steps.shape[0] - 1):
        if not (judged_step[k - 1] and judged_step[k] and judged_step[k + 1]):
            continue
        before, now, after = steps[k - 1], steps[k], steps[k + 1]
        same_way = np.sign(before) == np.sign(after)
        floor = np.minimum(np.abs(before), np.abs(after))
        if np.any(same_way & (floor > 1e-3) & (np.abs(now) < floor / 4.0)):
            stalled += 1
    figures["stalled_cycles"] = stalled
    external = [i for i, a in enumerate(axes) if a.startswith("E")]
    if external and steps.size:
        figures["setpoint_path_mm"] = float(np.abs(steps[:, external]).sum())
    return figures


def simulator_for_cell(
    robot: str,
    driver_address: tuple[str, int],
    *,
    cycle_s: float,
    start: list[float] | None = None,
    **options: Any,
) -> RsiRobotSimulator:
    """A simulator of the cell's FR or GR: its start pose, AXISCORR limits, and the speed
    (URDF) and acceleration (``robots/cell.toml``) limits it monitors."""
    from app.drivers.rsi_mapping import robot_mapping
    from app.kinematics import CellModel, load_cell_description

    cell = CellModel(load_cell_description())
    mapping = robot_mapping(cell, robot)
    index = cell.fr if robot == "fr" else cell.gr
    home = mapping.values_by_axis(mapping.to_rsi(cell.neutral()[index.q_slice]))
    order = [a for a in ARM_AXES + EXTERNAL_AXES if a in mapping.axes]
    if start is not None:
        if len(start) != len(order):
            raise ValueError(f"--start takes {len(order)} values ({', '.join(order)})")
        home = dict(zip(order, start, strict=True))
    speeds = mapping.values_by_axis(mapping.rate_to_rsi(index.velocity_limit))
    accelerations = mapping.values_by_axis(mapping.max_acceleration)
    options.setdefault("speed_limit", speeds)
    options.setdefault("acceleration_limit", accelerations)
    # AXISCORR as the KRL program sets it at run time: the software limits (the URDF's joint
    # range) around the measured start pose.
    low, high = mapping.limits_to_rsi(index.lower, index.upper)
    start_pose = mapping.from_axis_values(home)
    return RsiRobotSimulator(
        driver_address,
        home,
        cycle_s=cycle_s,
        corr_min=mapping.values_by_axis(low - start_pose),
        corr_max=mapping.values_by_axis(high - start_pose),
        **options,
    )
