"""The camera's video over WebRTC from a real server: negotiated through REST behind the
session, received by a real WebRTC peer (aiortc, as a console's browser would), closed on
logout; a malformed offer is a 400; without a camera an offer is a 404."""

from __future__ import annotations

import asyncio
import os
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from aiortc import RTCPeerConnection, RTCSessionDescription
from support.console_socket import ConsoleSocket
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


async def _receive(
    server: ServerProcess, token: str, frames: int, logout_after: bool = False, codec: str = "VP8"
) -> dict:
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
        offered = [line.split()[1] for line in body["sdp"].splitlines() if line.startswith("a=rtpmap:")]
        assert offered and {name.split("/")[0] for name in offered} <= {codec, "rtx"}  # the setting's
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


def test_h264_is_offered_alone_when_it_is_the_setting(tmp_path: Path) -> None:
    server = start_server(tmp_path / "data", LCP_CAMERA_SOURCE=SOURCE, LCP_VIDEO_CODEC="h264")
    try:
        result = asyncio.run(_receive(server, server.login(), frames=10, codec="H264"))
        assert result["frames"] >= 10 and result["status"]["codec"] == "h264"
    finally:
        server.stop()


async def _receive_eyes(server: ServerProcess, token: str, eyes: int) -> list[tuple[int, int]]:
    """Negotiate ``eyes`` receive-only video transceivers; the first frame's size of each."""
    peer = RTCPeerConnection()
    transceivers = [peer.addTransceiver("video", direction="recvonly") for _ in range(eyes)]
    sizes: dict[int, tuple[int, int]] = {}
    readers: list[asyncio.Task] = []
    both = asyncio.Event()

    @peer.on("track")
    def on_track(track) -> None:
        index = next(i for i, t in enumerate(transceivers) if t.receiver.track is track)

        async def read() -> None:
            frame = await track.recv()
            sizes[index] = (frame.width, frame.height)
            if len(sizes) == eyes:
                both.set()

        readers.append(asyncio.ensure_future(read()))

    await peer.setLocalDescription(await peer.createOffer())
    async with httpx.AsyncClient(base_url=server.http, headers=_auth(token), timeout=20.0) as client:
        answer = (
            await client.post("/api/video/offer", json={"type": "offer", "sdp": peer.localDescription.sdp})
        ).json()
    await peer.setRemoteDescription(RTCSessionDescription(sdp=answer["sdp"], type=answer["type"]))
    await asyncio.wait_for(both.wait(), 20.0)
    await peer.close()
    return [sizes[i] for i in range(eyes)]


def test_a_stereo_camera_sends_its_left_eye_first_and_its_right_eye_second(tmp_path: Path) -> None:
    server = start_server(
        tmp_path / "data",
        LCP_CAMERA_SOURCE="lavfi:testsrc2=size=320x240:rate=30",
        LCP_CAMERA_SOURCE_RIGHT="lavfi:testsrc2=size=160x120:rate=30",
    )
    try:
        token = server.login()
        status = httpx.get(server.http + "/api/video", headers=_auth(token)).json()
        assert status["stereo"] and status["right_status"] == "live"
        assert asyncio.run(_receive_eyes(server, token, 2)) == [(320, 240), (160, 120)]
        assert asyncio.run(_receive_eyes(server, token, 1)) == [(320, 240)]  # a console showing one eye
    finally:
        server.stop()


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


def test_a_sessions_camera_video_is_recorded_beside_it_and_downloaded(camera_server) -> None:
    token = camera_server.login()
    console = ConsoleSocket(camera_server.ws, token=token)
    try:
        console.wait_for(lambda s: s["controller"] and s["recording"]["file"] is not None)
        recording = console.state["recording"]["file"]
        time.sleep(2.0)  # the session's video: some 60 frames
        console.send_raw('{"type": "release_control"}')

        def finished() -> dict | None:
            listing = httpx.get(camera_server.http + "/api/recordings", headers=_auth(token)).json()
            entry = next((r for r in listing if r["id"] == recording), None)
            ready = entry is not None and entry["finished"] and entry["video_bytes"]
            return entry if ready else None

        deadline = time.monotonic() + 15.0
        while finished() is None:
            assert time.monotonic() < deadline, "the recording did not finish"
            time.sleep(0.1)
    finally:
        console.close()
    url = camera_server.http + f"/api/recordings/{recording}/video"
    deadline = time.monotonic() + 5.0
    # The video file closes within a moment of the session's (the web side follows it).
    while (answer := httpx.get(url, headers=_auth(token))).status_code == 409:
        assert time.monotonic() < deadline, "the video file was not finished"
        time.sleep(0.1)
    assert answer.status_code == 200, answer.text
    frames = _h264_frames(answer.content)
    assert len(frames) >= 30 and (frames[0].width, frames[0].height) == (320, 240)
    other = httpx.get(
        camera_server.http + "/api/recordings/20261223T000000-000000-00000000/video", headers=_auth(token)
    )
    assert other.status_code == 404


def _h264_frames(data: bytes) -> list:
    """The frames of a downloaded video file, read with the mcap reader and decoded by FFmpeg."""
    import io

    import av
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    reader = make_reader(io.BytesIO(data), decoder_factories=[DecoderFactory()])
    decoder = av.CodecContext.create("h264", "r")
    frames = []
    for _, channel, _, video in reader.iter_decoded_messages():
        assert channel.topic == "/camera/video" and video.format == "h264"
        frames.extend(decoder.decode(av.Packet(video.data)))
    return frames


CPU_WARNING = "share the control process's CPUs"


def test_a_camera_without_a_cpu_for_the_control_process_is_warned_of(camera_server, tmp_path: Path) -> None:
    assert CPU_WARNING in camera_server.log_path.read_text()  # unpinned, the default
    cpu = max(os.sched_getaffinity(0))
    pinned = start_server(tmp_path / "data", LCP_CAMERA_SOURCE=SOURCE, LCP_CONTROL_CPU=str(cpu))
    try:
        token = pinned.login()
        assert httpx.get(pinned.http + "/api/video", headers=_auth(token)).json()["configured"]
    finally:
        pinned.stop()
    assert CPU_WARNING not in pinned.log_path.read_text()
