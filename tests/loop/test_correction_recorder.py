"""The correction recorder: finished corrections reach the writer's queue, never blocking."""

from __future__ import annotations

import queue
from types import SimpleNamespace

import numpy as np

from app.loop.correction_recorder import CorrectionRecorder


def _report(trained: bool, policy_tick: bool = True):
    return SimpleNamespace(
        trained=trained,
        policy_tick=policy_tick,
        error=-0.02 if trained else 0.0,
        position=np.array([2.0, 0.0, 1.0]),
    )


def test_an_episode_is_handed_on_when_the_zoom_axis_is_back_in_its_dead_band():
    requests: queue.Queue = queue.Queue(maxsize=4)
    recorder = CorrectionRecorder(requests, flush_interval=10.0)
    for k in range(3):
        recorder.record(_report(True), "ada", "tool", -1.0, k + 1, now=0.1 * k, halted=False)
    assert requests.empty()
    recorder.record(_report(False), "ada", "tool", 0.0, 0, now=0.4, halted=False)
    request = requests.get_nowait()
    assert (request.operator, request.tool) == ("ada", "tool")
    assert [c.memory_revision for c in request.corrections] == [1, 2, 3]


def test_a_long_correction_is_handed_on_every_flush_interval():
    requests: queue.Queue = queue.Queue(maxsize=4)
    recorder = CorrectionRecorder(requests, flush_interval=0.25)
    for k in range(6):
        recorder.record(_report(True), "ada", "tool", -1.0, k + 1, now=0.1 * k, halted=False)
    assert requests.qsize() >= 1


def test_a_halt_or_another_key_ends_the_episode():
    requests: queue.Queue = queue.Queue(maxsize=4)
    recorder = CorrectionRecorder(requests, flush_interval=10.0)
    recorder.record(_report(True), "ada", "tool", -1.0, 1, now=0.0, halted=False)
    recorder.record(_report(False, policy_tick=False), "ada", "tool", 0.0, 0, now=0.01, halted=True)
    assert requests.qsize() == 1
    recorder.record(_report(True), "ada", "tool", -1.0, 2, now=0.1, halted=False)
    recorder.record(_report(True), "bob", "tool", -1.0, 1, now=0.2, halted=False)
    assert requests.qsize() == 2


def test_a_full_queue_keeps_the_records_for_the_next_try():
    requests: queue.Queue = queue.Queue(maxsize=1)
    requests.put_nowait("something else")
    recorder = CorrectionRecorder(requests, flush_interval=10.0)
    recorder.record(_report(True), "ada", "tool", -1.0, 1, now=0.0, halted=False)
    recorder.record(_report(False), "ada", "tool", 0.0, 0, now=0.1, halted=False)
    assert requests.qsize() == 1
    requests.get_nowait()
    recorder.flush()
    assert len(requests.get_nowait().corrections) == 1
