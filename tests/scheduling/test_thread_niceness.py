"""Background threads yield the CPU to the control loop: their own nice value, not the process's."""

from __future__ import annotations

import os
import threading

from app.scheduling.thread_niceness import BACKGROUND_NICE, make_this_thread_nice, thread_nice_value


def _in_a_thread(function):
    result = {}
    thread = threading.Thread(target=lambda: result.setdefault("value", function()))
    thread.start()
    thread.join()
    return result["value"]


def test_a_thread_made_nice_runs_at_the_background_nice_value_and_the_others_do_not() -> None:
    before = thread_nice_value()
    assert _in_a_thread(lambda: (make_this_thread_nice(), thread_nice_value())) == (True, BACKGROUND_NICE)
    assert thread_nice_value() == before == os.getpriority(os.PRIO_PROCESS, 0)


def test_a_thread_started_by_a_nice_thread_is_nice_too() -> None:
    def start_a_child() -> int:
        make_this_thread_nice()
        return _in_a_thread(thread_nice_value)

    assert _in_a_thread(start_a_child) == BACKGROUND_NICE


def test_a_thread_already_nicer_is_left_as_it_is() -> None:
    def nicer() -> int:
        os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), 15)
        make_this_thread_nice()
        return thread_nice_value()

    assert _in_a_thread(nicer) == 15
