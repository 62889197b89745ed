"""The video peers' threads yield the CPU to the control loop: the encoders under SCHED_IDLE,
the event loop (which also carries the input channel) at nice 10 only."""

from __future__ import annotations

import asyncio
import os
import threading

from app.scheduling.thread_niceness import BACKGROUND_NICE, thread_nice_value, thread_runs_idle
from app.video.video_peers import VideoPeers


def _policy() -> tuple[bool, int]:
    return thread_runs_idle(), thread_nice_value()


def test_encoders_run_idle_and_the_peers_loop_runs_nice() -> None:
    peers = VideoPeers(None)
    peers.start()
    try:
        loop = peers._loop

        async def in_the_loop_and_its_executor() -> tuple[tuple[bool, int], tuple[bool, int]]:
            # aiortc's senders encode through the loop's default executor, as here.
            return _policy(), await asyncio.get_running_loop().run_in_executor(None, _policy)

        in_loop, in_encoder = asyncio.run_coroutine_threadsafe(in_the_loop_and_its_executor(), loop).result(
            10.0
        )
    finally:
        peers.stop()
    assert in_loop == (False, BACKGROUND_NICE)
    assert in_encoder == (True, BACKGROUND_NICE)
    assert not thread_runs_idle(threading.get_native_id())
    assert os.getpriority(os.PRIO_PROCESS, 0) < BACKGROUND_NICE
