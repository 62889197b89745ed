"""Real-time priority (SCHED_FIFO) of the calling thread, ahead of every normal thread."""

from __future__ import annotations

import os


def take_realtime_priority(priority: int) -> str | None:
    """Run the calling thread under SCHED_FIFO at ``priority`` (1–99); None once it does,
    else why not (it needs CAP_SYS_NICE, root, or a systemd unit's
    ``CPUSchedulingPolicy=fifo``; and Linux). The thread keeps normal scheduling then."""
    try:  # on Linux, pid 0 is the calling thread
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (AttributeError, OSError) as error:
        return str(error) or type(error).__name__
    return None
