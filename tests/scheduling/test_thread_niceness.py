"""Background threads yield the CPU to the control loop: their own nice value and SCHED_IDLE,
not the process's."""

from __future__ import annotations

import os
import threading

from app.scheduling.thread_niceness import (
    BACKGROUND_NICE,
    make_this_thread_idle,
    make_this_thread_nice,
    thread_nice_value,
    thread_runs_idle,
)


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


def test_a_thread_made_idle_runs_under_sched_idle_and_the_others_do_not() -> None:
    assert not thread_runs_idle()
    assert _in_a_thread(lambda: (make_this_thread_idle(), thread_runs_idle())) == (True, True)
    assert not thread_runs_idle()
    assert os.sched_getscheduler(0) == os.SCHED_OTHER  # the process's main thread is untouched


def test_a_thread_started_by_an_idle_thread_is_idle_and_nice_too() -> None:
    def start_a_child() -> tuple[bool, int]:
        make_this_thread_idle()
        return _in_a_thread(lambda: (thread_runs_idle(), thread_nice_value()))

    assert _in_a_thread(start_a_child) == (True, BACKGROUND_NICE)


def test_another_threads_policy_is_read_by_its_id() -> None:
    ready, done = threading.Event(), threading.Event()

    def idle_until_done() -> None:
        make_this_thread_idle()
        ready.set()
        done.wait(5.0)

    thread = threading.Thread(target=idle_until_done)
    thread.start()
    try:
        assert ready.wait(5.0)
        assert thread.native_id is not None and thread_runs_idle(thread.native_id)
        assert not thread_runs_idle(threading.get_native_id())
    finally:
        done.set()
        thread.join()
