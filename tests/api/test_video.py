"""The camera's video over WebRTC from a real server: negotiated through REST behind the
session, received by a real WebRTC peer (aiortc, as a console's browser would), closed on
logout; a malformed offer is a 400; without a camera an offer is a 404."""

from __future__ import annotations

import asyncio
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from aiortc import RTCPeerConnection, RTCSessionDescription
from support.served_app import ServerProcess, start_server

pytestmark = pytest.mark.slow  # real servers

SOURCE = "lavfi:testsrc2=size=320x240:rate=30"


@pytest.fixture(scope="module")
def camera_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServerProcess]:
    server = start_server(tmp_path_factory.mktemp("video") / "data", LCP_CAMERA_SOURCE=SOURCE)
    yield server
    server.stop()


def _auth(token: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {token}"}


async def _receive(server: ServerProcess, token: str, frames: int, logout_after: bool = False) -> dict:
    """Negotiate a receive-only peer through REST and count the frames it decodes."""
    peer = RTCPeerConnection()
    peer.addTransceiver("video", direction="recvonly")
    received: list[object] = []
    readers: list[asyncio.Task] = []
    ended = asyncio.Event()
    got = asyncio.Event()

    @peer.on("track")
    def on_track(track) -> None:
        async def read() -> None:
            try:
                while True:
                    received.append(await track.recv())
                    if len(received) >= frames:
                        got.set()
            except Exception:  # the track ended (MediaStreamError)
                ended.set()

        readers.append(asyncio.ensure_future(read()))

    await peer.setLocalDescription(await peer.createOffer())
    async with httpx.AsyncClient(base_url=server.http, headers=_auth(token), timeout=20.0) as client:
        answer = await client.post(
            "/api/video/offer", json={"type": "offer", "sdp": peer.localDescription.sdp}
        )
        assert answer.status_code == 200, answer.text
        body = answer.json()
        await peer.setRemoteDescription(RTCSessionDescription(sdp=body["sdp"], type=body["type"]))
        await asyncio.wait_for(got.wait(), 20.0)
        status = (await client.get("/api/video")).json()
        result = {"frames": len(received), "status": status, "peer": body["peer"], "first": received[0]}
        if logout_after:
            began = time.monotonic()
            assert (await client.post("/api/logout")).status_code == 204
            await asyncio.wait_for(ended.wait(), 5.0)
            result["ended_after_s"] = time.monotonic() - began
    await peer.close()
    return result


def test_a_console_receives_the_camera_over_webrtc(camera_server) -> None:
    result = asyncio.run(_receive(camera_server, camera_server.login(), frames=15))
    assert result["frames"] >= 15
    assert (result["first"].width, result["first"].height) == (320, 240)
    status = result["status"]
    assert status["configured"] and status["status"] == "live" and status["viewers"] >= 1
    assert status["codec"] == "vp8" and status["paced_epoch_ms"] > 0 and status["nominal_fps"] == 30.0


def test_a_logout_ends_that_consoles_video_within_a_second(camera_server) -> None:
    result = asyncio.run(_receive(camera_server, camera_server.login(), frames=5, logout_after=True))
    assert result["ended_after_s"] < 1.0


@pytest.mark.parametrize(
    "body",
    [
        {"type": "offer", "sdp": "v=0\r\nthis is not an SDP\r\n"},
        {"type": "offer", "sdp": "v=0\r\no=- 1 1 IN IP4 0.0.0.0\r\ns=-\r\nt=0 0\r\n"},  # no video
        {"type": "answer", "sdp": "v=0\r\n"},
        {"type": "offer", "sdp": "x" * 70000},
        {"type": "offer"},
    ],
)
def test_an_offer_that_cannot_be_answered_is_a_4xx(camera_server, body) -> None:
    token = camera_server.login()
    answer = httpx.post(camera_server.http + "/api/video/offer", json=body, headers=_auth(token))
    assert 400 <= answer.status_code < 500, answer.text
    status = httpx.get(camera_server.http + "/api/video", headers=_auth(token)).json()
    assert status["status"] == "live"  # the camera goes on


def test_the_video_needs_a_session(camera_server) -> None:
    assert httpx.get(camera_server.http + "/api/video").status_code == 401
    answer = httpx.post(camera_server.http + "/api/video/offer", json={"type": "offer", "sdp": "v=0\r\n"})
    assert answer.status_code == 401


def test_without_a_camera_there_is_no_video_to_offer(tmp_path: Path) -> None:
    server = start_server(tmp_path / "data")
    try:
        token = server.login()
        status = httpx.get(server.http + "/api/video", headers=_auth(token)).json()
        assert status["configured"] is False and status["status"] == "none"
        answer = httpx.post(
            server.http + "/api/video/offer", json={"type": "offer", "sdp": "v=0\r\n"}, headers=_auth(token)
        )
        assert answer.status_code == 404 and "LCP_CAMERA_SOURCE" in answer.json()["detail"]
    finally:
        server.stop()
