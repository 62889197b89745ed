"""CPU affinity of a whole process: a core of its own for the control loop.

``os.sched_setaffinity(0, …)`` moves only the calling thread on Linux; these functions
move every thread of the process (threads started later inherit it from their parent).
"""

from __future__ import annotations

import os
from pathlib import Path


class AffinityError(OSError):
    """The process cannot be pinned as asked."""


def usable_cpus() -> set[int]:
    """The CPUs this process may run on now."""
    if not hasattr(os, "sched_getaffinity"):
        raise AffinityError("CPU affinity needs Linux (os.sched_setaffinity)")
    return set(os.sched_getaffinity(0))


def pin_process(cpus: set[int]) -> None:
    """Run every thread of this process on ``cpus`` only.

    Raises:
        AffinityError: ``cpus`` is empty, or the system refused (no such CPU, or one
            outside this process's cpuset).
    """
    usable_cpus()  # refuses where there is no affinity to set
    if not cpus:
        raise AffinityError("cannot pin to no CPU at all")
    for thread_id in _thread_ids():
        try:
            os.sched_setaffinity(thread_id, cpus)
        except ProcessLookupError:  # the thread ended meanwhile
            continue
        except OSError as error:
            raise AffinityError(
                f"cannot pin to CPUs {sorted(cpus)} ({error.strerror}); this "
                f"machine has {os.cpu_count()} CPUs, from 0"
            ) from error


def _thread_ids() -> list[int]:
    tasks = Path(f"/proc/{os.getpid()}/task")
    return [int(entry.name) for entry in tasks.iterdir()] if tasks.is_dir() else [0]
