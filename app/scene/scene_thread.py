"""A fixed-rate worker thread that measures its own CPU time.

The 3D scene is updated here, never in the control loop: the thread reads the loop's
latest snapshot by reference and sleeps to its next deadline. Missed deadlines are
skipped rather than caught up, as the control loop does. CPU time comes from
``time.thread_time()`` inside the thread, so it counts this thread only.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ThreadStats:
    """Work done by the thread since it started or since the last reset."""

    steps: int  # step() calls
    cpu_seconds: float  # [s] CPU time of the thread
    wall_seconds: float  # [s] wall-clock time
    errors: int  # step() calls that raised

    @property
    def rate_hz(self) -> float:
        """Achieved step rate [Hz]."""
        return self.steps / self.wall_seconds if self.wall_seconds > 0 else 0.0

    @property
    def cpu_share(self) -> float:
        """CPU time as a share of one core (0..1)."""
        return self.cpu_seconds / self.wall_seconds if self.wall_seconds > 0 else 0.0


class RateThread:
    """Calls ``step()`` every ``1 / rate_hz`` seconds in a daemon thread."""

    def __init__(self, step: Callable[[], None], rate_hz: float, name: str = "scene") -> None:
        if not 0.0 < rate_hz <= 120.0:
            raise ValueError(f"rate_hz must be in (0, 120], got {rate_hz!r}")
        self.step = step
        self.period = 1.0 / rate_hz  # [s]
        self.name = name
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()
        self._steps = 0
        self._errors = 0
        self._cpu = 0.0  # [s] since the last reset
        self._reset_cpu = 0.0  # thread_time() at the last reset
        self._reset_wall = time.perf_counter()
        self._reset_requested = False

    def start(self) -> None:
        """Start the thread (once)."""
        if self._thread is not None:
            raise RuntimeError(f"{self.name} thread already started")
        self._thread = threading.Thread(target=self._run, name=self.name, daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 5.0) -> None:
        """Ask the thread to stop and wait for it."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=timeout)

    @property
    def running(self) -> bool:
        """Whether the thread is alive."""
        return self._thread is not None and self._thread.is_alive()

    def stats(self) -> ThreadStats:
        """Steps, CPU and wall time since the start or the last :meth:`reset_stats`."""
        with self._lock:
            return ThreadStats(self._steps, self._cpu, time.perf_counter() - self._reset_wall, self._errors)

    def reset_stats(self) -> None:
        """Start the figures afresh (takes effect at the thread's next step)."""
        with self._lock:
            self._reset_requested = True

    def _run(self) -> None:
        self._reset_cpu = time.thread_time()
        clock = time.perf_counter
        deadline = clock()
        while not self._stop.is_set():
            try:
                self.step()
                failed = False
            except Exception:  # a drawing bug must not end the scene; the log says why
                log.exception("%s step failed", self.name)
                failed = True
            with self._lock:
                if self._reset_requested:
                    self._reset_requested = False
                    self._steps, self._errors = 0, 0
                    self._reset_cpu, self._reset_wall = time.thread_time(), clock()
                else:
                    self._steps += 1
                    self._errors += failed
                self._cpu = time.thread_time() - self._reset_cpu
            deadline += self.period
            delay = deadline - clock()
            if delay < 0.0:  # late: skip the missed slots instead of bursting
                deadline += self.period * int(-delay / self.period + 1)
                delay = deadline - clock()
            self._stop.wait(max(delay, 0.0))
