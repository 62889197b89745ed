"""Background threads that yield the CPU to the control loop: per-thread nice and SCHED_IDLE.

On Linux every thread has its own nice value and scheduling policy (``setpriority`` and
``sched_setscheduler`` on its thread id), and threads it starts inherit both.

- At nice 10 a thread gets about a tenth of the CPU share of one at nice 0 when they compete
  (the kernel's weight table: 110 against 1024). The video peers' event loop runs so: it also
  carries the operator's input data channel, which must not starve.
- Under ``SCHED_IDLE`` a thread runs only on CPU time no normal thread wants (weight 3), and a
  normal thread that wakes up preempts it at once instead of waiting for the scheduler's
  wake-up granularity. The bulk of the video's CPU runs so: the camera's capture and decoding,
  the viewers' encoders and the video recorder. When the cores are idle they take what they
  need; when the control process's tick wakes, it has a core at once. Linux lets any thread
  lower itself to ``SCHED_IDLE`` without privileges (sched(7)).
"""

from __future__ import annotations

import contextlib
import logging
import os
import threading

log = logging.getLogger(__name__)
BACKGROUND_NICE = 10  # nice value of the video threads


def make_this_thread_nice(nice: int = BACKGROUND_NICE) -> bool:
    """Raise the calling thread's nice value to ``nice`` (never lower it); False if refused."""
    if not hasattr(os, "setpriority"):
        return False
    thread = threading.get_native_id()
    try:
        current = os.getpriority(os.PRIO_PROCESS, thread)
        if current < nice:
            os.setpriority(os.PRIO_PROCESS, thread, nice)
        return True
    except OSError as error:
        with contextlib.suppress(Exception):
            log.debug("could not make thread %d nice: %s", thread, error)
        return False


def make_this_thread_idle() -> bool:
    """Put the calling thread under ``SCHED_IDLE`` (and at nice 10 should that be refused).

    True when the thread runs under ``SCHED_IDLE``; False when only the nice value (or
    nothing) could be set.
    """
    make_this_thread_nice()
    if not hasattr(os, "SCHED_IDLE"):
        return False
    thread = threading.get_native_id()
    try:
        os.sched_setscheduler(thread, os.SCHED_IDLE, os.sched_param(0))
        return True
    except OSError as error:
        with contextlib.suppress(Exception):
            log.debug("could not put thread %d under SCHED_IDLE: %s", thread, error)
        return False


def thread_nice_value() -> int:
    """The calling thread's nice value."""
    return os.getpriority(os.PRIO_PROCESS, threading.get_native_id())


def thread_runs_idle(thread_id: int | None = None) -> bool:
    """Whether a thread (the calling one by default) runs under ``SCHED_IDLE``."""
    native = threading.get_native_id() if thread_id is None else thread_id
    return hasattr(os, "SCHED_IDLE") and os.sched_getscheduler(native) == os.SCHED_IDLE
