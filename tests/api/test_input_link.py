"""Driving over an emulated Internet line: a real server, its websocket through a loopback
proxy that delays and holds the stream (as TCP does after a lost segment), its WebRTC input
channel through a UDP relay that delays and drops datagrams (app/bench/link_console.py).

Short input gaps hold the robots and resume without a re-press; a gap of a second halts and
asks for it; the channel carries input, a release and an e-stop through a held websocket.
(The figures over 60 s are ``bench link``'s; these drives are a few seconds.)"""

from __future__ import annotations

import asyncio
import json
import time
from collections.abc import Iterator

import httpx
import pytest
from support.served_app import ServerProcess, start_server

from app.bench.link_console import Line, LinkConsole

pytestmark = pytest.mark.slow  # a real server, and drives of seconds

DELAY = {"delay_ms": 25.0, "jitter_ms": 8.0}
HELD = 800.0  # [ms] a stream held this long in every second: the websocket is mostly stuck


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServerProcess]:
    served = start_server(tmp_path_factory.mktemp("link") / "data")
    yield served
    served.stop()


@pytest.fixture(scope="module")
def token(server: ServerProcess) -> str:
    return server.login()


def _state(server: ServerProcess, token: str) -> dict:
    """The state read directly, not over the emulated line."""
    return httpx.get(server.http + "/api/state", headers={"Authorization": f"Bearer {token}"}).json()


def _viewers(server: ServerProcess, token: str) -> int:
    """The service's open WebRTC peers."""
    headers = {"Authorization": f"Bearer {token}"}
    return httpx.get(server.http + "/api/video", headers=headers).json()["viewers"]


def _reset_estop(server: ServerProcess, token: str) -> None:
    httpx.post(server.http + "/api/estop/reset", headers={"Authorization": f"Bearer {token}"})


async def _drive(server: ServerProcess, token: str, line: Line, seconds: float):
    console = LinkConsole(server.http, server.port, token, line)
    try:
        await console.open()
        drive = await console.drive(seconds)
        assert console.errors.empty(), "a copy that came second is dropped without a word"
        return drive, console.proxy.holds
    finally:
        await console.close()


def test_short_stream_holds_only_hold_the_robots_and_motion_resumes_by_itself(server, token) -> None:
    line = Line("held websocket", **DELAY, hold_every_s=2.0, hold_ms=250.0, channel=False)
    drive, stream_holds = asyncio.run(_drive(server, token, line, seconds=7.0))
    assert stream_holds >= 3
    assert drive.holds >= 1, "a 275 ms gap in the input is a hold"
    assert drive.rearms == 0 and drive.halts == 0, drive.halt_reasons
    assert drive.travelled_m > 0.5


def test_the_channel_carries_input_through_the_websockets_holds(server, token) -> None:
    line = Line("held websocket, lossy channel", **DELAY, hold_every_s=2.0, hold_ms=250.0, loss=0.02)
    drive, stream_holds = asyncio.run(_drive(server, token, line, seconds=7.0))
    assert stream_holds >= 3
    # Without the channel every stream hold is an input hold (the test above); with it,
    # the input goes on, but for what a loaded machine's scheduler adds on its own.
    assert drive.holds < stream_holds / 2 and drive.rearms == 0, drive.halt_reasons


def test_a_gap_of_a_second_halts_and_asks_for_the_re_press(server, token) -> None:
    line = Line("a second lost", **DELAY, hold_every_s=3.0, hold_ms=1000.0, channel=False)
    drive, stream_holds = asyncio.run(_drive(server, token, line, seconds=4.0))
    assert stream_holds >= 1
    assert drive.rearms >= 1 and "input older than 100 ms" in drive.halt_reasons


async def _while_the_websocket_is_held(server: ServerProcess, token: str, act: str) -> float:
    """Drive with the channel over a websocket held 800 ms in every second; then ``act``
    (release the deadman, or e-stop) and return how long until the service shows it."""
    line = Line("mostly held websocket", **DELAY, hold_every_s=1.0, hold_ms=HELD)
    console = LinkConsole(server.http, server.port, token, line)
    try:
        await console.open()
        await console.arm()
        console.axes["y"] = 0.5
        await asyncio.sleep(1.5)
        # Just after a hold began: the stream stays held for most of a second.
        deadline, holds = time.monotonic() + 5.0, console.proxy.holds
        while console.proxy.holds == holds:
            assert time.monotonic() < deadline, "the stream was not held"
            await asyncio.sleep(0.005)
        began = time.monotonic()
        if act == "release":
            console.deadman = False
            shown = lambda s: s["halt_reason"] == "deadman released"  # noqa: E731
        else:
            console.send_now({"type": "estop"})
            shown = lambda s: s["mode"] == "estop"  # noqa: E731
        while not shown(await asyncio.to_thread(_state, server, token)):
            assert time.monotonic() - began < 2.0, f"{act} not shown"
        return time.monotonic() - began
    finally:
        await console.close()
        _reset_estop(server, token)


def test_a_release_is_obeyed_through_a_held_websocket(server, token) -> None:
    took = asyncio.run(_while_the_websocket_is_held(server, token, "release"))
    # The websocket is held for 800 ms: shown well before, the release came by the channel.
    assert took < 0.5


def test_an_estop_goes_by_both_paths_and_the_first_stops_the_robots(server, token) -> None:
    took = asyncio.run(_while_the_websocket_is_held(server, token, "estop"))
    assert took < 0.5  # latched from the channel's copy: the websocket's was held for 0.8 s


async def _open_channel(server: ServerProcess, token: str) -> LinkConsole:
    console = LinkConsole(server.http, server.port, token, Line("direct"))
    await console.open()
    return console


def test_a_peer_of_another_session_cannot_be_bound(server, token) -> None:
    async def run() -> str:
        first = await _open_channel(server, token)
        other = LinkConsole(server.http, server.port, server.login(), Line("direct", channel=False))
        try:
            await other.open()
            peer = first.peer_id
            assert other.ws is not None
            await other.ws.send(json.dumps({"type": "input_channel", "peer": peer}))
            return await asyncio.wait_for(other.errors.get(), 5.0)
        finally:
            await other.close()
            await first.close()

    assert "belongs to another session" in asyncio.run(run())


def test_invalid_messages_on_the_channel_change_nothing_and_close_the_peer(server, token) -> None:
    async def run() -> tuple[str, str]:
        console = await _open_channel(server, token)
        try:
            await console.arm()
            before = _state(server, token)
            console.deadman = False  # the websocket's input stays valid and released
            for text in ('{"type": "input", "seq": 1e300}', "not json", '{"type": "take_control"}') * 4:
                console.channel.send(text)
            deadline = time.monotonic() + 5.0
            while (await asyncio.to_thread(_viewers, server, token)) > 0:
                assert time.monotonic() < deadline, "the peer was not closed"
                await asyncio.sleep(0.05)
            return before["mode"], _state(server, token)["halt_reason"]
        finally:
            await console.close()

    before, after = asyncio.run(run())
    assert before == "running" and after == "deadman released"
