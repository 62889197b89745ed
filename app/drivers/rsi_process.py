"""The RSI driver in a process of its own, so that its answers never wait on the control GIL.

:class:`RsiDriverProcess` is the :class:`~app.control.robot_driver.RobotDriver` the control
loop holds; the :class:`~app.drivers.rsi.RsiDriver` itself runs in a child process (spawned,
optionally pinned to a CPU). Commands, hold and queries go to the child over a pipe, served
by the child's main thread as typed messages (:mod:`app.drivers.rsi_process_messages`); the
measured positions, the link flag and a fault counter come back through shared memory,
written by the answering thread after each answer, so that ``read_positions`` and ``fault``
cost the loop no round trip.

Signals: the child ignores SIGINT and SIGTERM, which a terminal or systemd sends to the
whole process group; its parent closes it (a clean RSI stop). When the parent dies, the
child stops cleanly too.

CPUs: a child inherits the affinity of the thread that starts it, so a driver started by a
control process pinned to its CPU (``LCP_CONTROL_CPU``) would answer from that very CPU.
``cpus`` sets the child's CPUs before any of its threads starts (they inherit them); which
ones the service chooses is :func:`app.runtime.robot_drivers.rsi_cpus` (docs/rsi.md).
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
import os
import signal
import sys
import threading
import time
from multiprocessing.connection import Connection
from typing import Any, TypeVar, cast

import numpy as np

from app.drivers.rsi import RsiConnectionError, RsiDriver, no_session_error
from app.drivers.rsi_mapping import AxisMapping, robot_mapping
from app.drivers.rsi_process_messages import (
    ClearFault,
    Close,
    CommandPositions,
    Hold,
    Question,
    ReadCorrection,
    ReadFault,
    ReadStatus,
    Started,
    StartFailed,
)
from app.kinematics import CellModel
from app.scheduling.cpu_affinity import pin_process

log = logging.getLogger(__name__)
T = TypeVar("T")

_SEQ, _CONNECTED, _FAULT_VERSION, _HEADER = 0, 1, 2, 3  # shared layout: header, then positions
#: [s] longest any call waits for the child: a wedged child then halts the loop (a fault)
#: instead of hanging its tick; its answers are out of step after that, so it stays faulted.
REQUEST_TIMEOUT_S = 1.0
SWITCH_INTERVAL_S = 0.0002  # [s] longest the child's main thread keeps the GIL from the answers


class RsiAffinityError(OSError):
    """The driver process could not be moved to the CPUs asked for."""


class _Publisher:
    """Writes the driver's measured positions and flags into shared memory (a sequence lock)."""

    def __init__(self, driver: RsiDriver, shared: Any) -> None:
        self.driver = driver
        self.shared = shared
        self.lock = threading.Lock()
        self.fault: str | None = driver.fault
        self.version = 0

    def publish(self, blocking: bool = False) -> None:
        """Copy the state out; the answering thread never waits (it skips a busy turn)."""
        if not self.lock.acquire(blocking=blocking):
            return
        try:
            fault = self.driver.fault
            if fault != self.fault:
                self.fault = fault
                self.version += 1
            shared = self.shared
            shared[_SEQ] += 1  # odd: writing
            shared[_CONNECTED] = 1.0 if self.driver.connected else 0.0
            shared[_FAULT_VERSION] = float(self.version)
            shared[_HEADER:] = self.driver.read_positions().tolist()
            shared[_SEQ] += 1  # even: consistent
        finally:
            self.lock.release()


def _serve(arguments: dict, cpus: set[int] | None, shared: Any, connection: Connection) -> None:
    """The child process: run the driver, serve the parent's requests until told to close."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    # The main thread (the parent's requests) hands the GIL back to the answering thread soon
    # after a packet wakes it (Python's default would let it wait up to 5 ms).
    sys.setswitchinterval(SWITCH_INTERVAL_S)
    if cpus is not None:
        try:  # this process has one thread yet: the answering thread inherits the CPUs
            pin_process(cpus)
        except (OSError, AttributeError) as error:
            connection.send(StartFailed("affinity", f"cannot run on CPUs {sorted(cpus)} ({error})"))
            return
    try:
        driver = RsiDriver(**arguments)
    except (OSError, ValueError) as error:
        connection.send(StartFailed("driver", str(error)))
        return
    publisher = _Publisher(driver, shared)
    publisher.publish(blocking=True)
    driver.after_answer = publisher.publish
    driver.start()
    connection.send(Started(driver.address))
    parent = os.getppid()
    clean_stop_timeout_s = 2.0
    try:
        while os.getppid() == parent:
            if connection.poll(0.02):
                message = connection.recv()
                match message:
                    case CommandPositions(q, velocity):
                        driver.command_positions(
                            np.asarray(q, dtype=float),
                            None if velocity is None else np.asarray(velocity, dtype=float),
                        )
                    case Hold():
                        driver.hold()
                    case ReadStatus():
                        connection.send(
                            {
                                **driver.link_status(),
                                "process": os.getpid(),
                                "cpus": sorted(os.sched_getaffinity(0)),
                            }
                        )
                    case ReadFault():
                        connection.send(driver.fault)
                    case ClearFault():
                        connection.send(driver.clear_fault())
                    case ReadCorrection():
                        connection.send((driver.correction(), driver.start_pose()))
                    case Close(timeout_s):
                        clean_stop_timeout_s = timeout_s
                        break
            publisher.publish(blocking=True)  # a lost link shows without packets too
    except (EOFError, OSError):
        pass  # the parent is gone: stop as cleanly as the robot lets us
    finally:
        stopped = driver.close(clean_stop_timeout_s)
        publisher.publish(blocking=True)
        with contextlib.suppress(OSError, BrokenPipeError):
            connection.send(stopped)


class RsiDriverProcess:
    """An :class:`RsiDriver` answering from its own process (same arguments, plus ``cpus``:
    the CPUs the process runs on; None: those of the thread that creates it).

    Raises:
        RsiAffinityError: the process cannot run on ``cpus``.
        OSError: the driver cannot bind its port.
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
        cpus: set[int] | None = None,
        **options: Any,
    ) -> None:
        self.robot = robot
        self.label = robot.upper()
        self.mapping = mapping
        context = multiprocessing.get_context("spawn")
        self._shared = context.RawArray("d", _HEADER + mapping.dof)
        self._shared[_HEADER:] = np.asarray(initial_positions, dtype=float).tolist()
        self._connection, child = context.Pipe()
        arguments = dict(
            robot=robot,
            host=host,
            port=port,
            mapping=mapping,
            lower=lower,
            upper=upper,
            velocity_limit=velocity_limit,
            initial_positions=initial_positions,
            **options,
        )
        self._process = context.Process(
            target=_serve, args=(arguments, cpus, self._shared, child), name=f"rsi-{robot}", daemon=True
        )
        self._process.start()
        self._lock = threading.Lock()  # one request at a time over the pipe
        if not self._connection.poll(60.0):
            self._process.terminate()
            raise RsiConnectionError(f"{self.label} RSI driver process did not start")
        started = self._connection.recv()
        if isinstance(started, StartFailed):
            self._process.join()
            error = RsiAffinityError if started.kind == "affinity" else OSError
            raise error(f"{self.label} RSI driver: {started.reason}")
        self.address: tuple[str, int] = started.address
        self._fault_version = -1.0
        self._fault: str | None = None
        self._broken = False  # a request timed out: the pipe is out of step

    @property
    def pid(self) -> int:
        """The process id of the answering child."""
        return int(self._process.pid or 0)

    # -- RobotDriver ---------------------------------------------------------------------
    def read_positions(self) -> np.ndarray:
        """Measured joint positions [rad]/[m] (the child's last AIPos/EIPos; a copy)."""
        return np.array(self._consistent()[_HEADER:])

    def command_positions(self, q: np.ndarray, velocity: np.ndarray | None = None) -> None:
        """Send the target to the child (checked there, as :meth:`RsiDriver.command_positions`)."""
        self._send(
            CommandPositions(
                tuple(np.asarray(q, dtype=float).tolist()),
                None if velocity is None else tuple(np.asarray(velocity, dtype=float).tolist()),
            )
        )

    def hold(self) -> None:
        """Ramp to standstill from the child's next answer on."""
        self._send(Hold())

    # -- faults and status ---------------------------------------------------------------
    @property
    def fault(self) -> str | None:
        """Why the loop must halt for this robot (fetched from the child when it changes)."""
        if not self._process.is_alive():
            return f"{self.label} RSI driver process exited"
        if self._broken:
            return f"{self.label} RSI driver process not answering"
        version = self._consistent()[_FAULT_VERSION]
        if version != self._fault_version:
            try:
                fault = self._request(ReadFault())
            except TimeoutError:  # a wedged child: halt, and ask again next time
                return f"{self.label} RSI driver process not answering"
            self._fault, self._fault_version = fault, version
        return self._fault

    @property
    def halt_reason(self) -> str | None:
        """The same as :attr:`fault`."""
        return self.fault

    @property
    def connected(self) -> bool:
        """Whether an RSI session is up."""
        return self._process.is_alive() and self._consistent()[_CONNECTED] == 1.0

    def clear_fault(self) -> bool:
        """Clear a refused-command fault in the child (False while the link is down, or the
        child does not answer)."""
        try:
            return self._request(ClearFault())
        except TimeoutError:
            return False

    def link_status(self) -> dict:
        """The child driver's :meth:`RsiDriver.link_status`, plus its ``process`` id and the
        ``cpus`` it runs on."""
        if not self._process.is_alive():
            return {"driver": "rsi", "robot": self.robot, "connected": False, "fault": self.fault}
        return self._request(ReadStatus())

    def correction(self) -> np.ndarray:
        """The last correction sent [deg]/[mm], in model joint order."""
        return self._request(ReadCorrection())[0]

    def start_pose(self) -> np.ndarray:
        """The session's start pose [deg]/[mm], in model joint order."""
        return self._request(ReadCorrection())[1]

    def wait_ready(self, timeout: float) -> str | None:
        """Wait for an RSI session; None once one is up, else what to check."""
        try:
            self.wait_connected(timeout)
        except RsiConnectionError as error:
            return str(error)
        return None

    def wait_connected(self, timeout: float = 5.0) -> None:
        """Wait for an RSI session; raises :class:`RsiConnectionError` with what to check."""
        end = time.monotonic() + timeout
        while not self.connected:
            if time.monotonic() > end or not self._process.is_alive():
                try:
                    refused = self.link_status().get("session_refused")
                except TimeoutError:
                    refused = None
                raise no_session_error(self.label, self.address, timeout, refused)
            time.sleep(0.005)

    def close(self, clean_stop_timeout_s: float = 2.0) -> bool:
        """Stop the child after a clean RSI stop (:meth:`RsiDriver.close`); True if the robot
        was told to stop. A child that does not end is killed (SIGKILL: it ignores SIGTERM, which
        a terminal or systemd sends the whole process group), so that no process waits on it at
        exit; the controller then stops RSI by its Timeout."""
        stopped = False
        with contextlib.suppress(OSError, BrokenPipeError):
            self._send(Close(clean_stop_timeout_s))
            if self._connection.poll(clean_stop_timeout_s + 1.5):
                stopped = bool(self._connection.recv())
        self._process.join(timeout=3.0)
        if self._process.is_alive():
            log.warning("%s RSI driver process did not end after its stop; killing it", self.label)
            self._process.kill()
            self._process.join(timeout=2.0)
        self._connection.close()
        return stopped

    def __enter__(self) -> RsiDriverProcess:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- plumbing ------------------------------------------------------------------------
    def _consistent(self) -> list[float]:
        """A copy of the shared block that no write overlapped (the sequence lock's read side)."""
        shared = self._shared
        while True:
            before = shared[_SEQ]
            if before % 2 == 0:
                values = shared[:]
                if shared[_SEQ] == before:
                    return values
            time.sleep(0)

    def _send(self, message: object) -> None:
        """Send a command; dropped if the pipe stays busy (a wedged child: its fault halts)."""
        if not self._lock.acquire(timeout=REQUEST_TIMEOUT_S):
            return
        try:
            self._connection.send(message)
        finally:
            self._lock.release()

    def _request(self, question: Question[T], timeout: float = REQUEST_TIMEOUT_S) -> T:
        """The child's answer to ``question``; :class:`TimeoutError` if none comes in
        ``timeout`` [s] (the control tick must never wait on a wedged child for long)."""
        if self._broken:
            raise TimeoutError(f"{self.label} RSI driver process not answering")
        if not self._lock.acquire(timeout=timeout):
            raise TimeoutError(f"{self.label} RSI driver process busy")
        try:
            self._connection.send(question)
            if not self._connection.poll(timeout):
                # The answer may still come: this pipe is out of step from now on, so the
                # driver is done; the loop halts on the fault and the child is closed.
                self._broken = True
                raise TimeoutError(f"{self.label} RSI driver process not answering")
            return cast(T, self._connection.recv())
        finally:
            self._lock.release()


def build_rsi_driver_process(
    cell: CellModel,
    robot: str,
    host: str,
    port: int,
    *,
    sen_type: str = "ImFree",
    cycle_s: float = 0.004,
    cpus: set[int] | None = None,
    **options: Any,
) -> RsiDriverProcess:
    """The RSI driver of ``robot`` ("fr" or "gr") answering from its own process (started),
    on ``cpus`` (None: those of the calling thread)."""
    index = cell.fr if robot == "fr" else cell.gr
    return RsiDriverProcess(
        robot,
        host,
        port,
        robot_mapping(cell, robot),
        index.lower,
        index.upper,
        index.velocity_limit,
        cell.neutral()[index.q_slice],
        cpus=cpus,
        sen_type=sen_type,
        cycle_s=cycle_s,
        **options,
    )
