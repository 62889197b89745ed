"""Background threads that yield the CPU to the control loop: a higher nice value per thread.

On Linux every thread has its own nice value (``setpriority`` on its thread id), and the
scheduler gives a thread at nice 10 about a tenth of the CPU share of one at nice 0 when
they compete. The camera's capture, the viewers' encoders and the video recorder run so:
when the cores are busy, the control process (nice 0) and the web server's event loop go
first; when they are idle, the video takes what it needs.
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


def thread_nice_value() -> int:
    """The calling thread's nice value."""
    return os.getpriority(os.PRIO_PROCESS, threading.get_native_id())
