"""Every control session is recorded to an MCAP file that Foxglove reads: a real server is
driven over its websocket, the recording is downloaded over REST and read back with the
``mcap`` reader and Foxglove's protobuf decoder, not with the code that wrote it."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import numpy as np
import pytest
from foxglove.messages import FrameTransforms, Log
from mcap.decoder import DecoderFactory as McapDecoderFactory
from mcap.reader import make_reader
from mcap.records import Message
from mcap.stream_reader import StreamReader
from mcap_protobuf.decoder import DecoderFactory
from support.console_socket import ConsoleSocket
from support.operator_moves import arm
from support.served_app import ServerProcess, start_server

from app.recording.recordings_folder import is_finished
from app.recording.session_reader import read_session
from app.scene.session_playback import SessionPlayback

pytestmark = pytest.mark.slow  # real servers, driven for seconds

TOPICS = {
    "/control/tick": ("lcp.ControlTick", "jsonschema", "json"),
    "/control/input": ("lcp.JoystickInput", "jsonschema", "json"),
    "/learning/correction": ("lcp.Correction", "jsonschema", "json"),
    "/tf": ("foxglove.FrameTransforms", "protobuf", "protobuf"),
    "/events": ("foxglove.Log", "protobuf", "protobuf"),
}


def _auth(token: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {token}"}


def _wait(predicate, timeout: float = 10.0) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.05)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory) -> Iterator[tuple[ServerProcess, Path]]:
    """A server, and the recording of one session on it, downloaded: jog, a halt, an e-stop
    through REST and its reset, more jogging, then control released."""
    folder = tmp_path_factory.mktemp("recordings")
    server = start_server(folder / "data")
    token = server.login()
    console = ConsoleSocket(server.ws, token=token)
    console.wait_for(lambda s: s["controller"])
    arm(console)
    console.set_input(deadman=True, x=0.6)
    time.sleep(1.5)
    console.set_input(deadman=False)  # a halt
    console.wait_for(lambda s: s["halt_reason"] == "deadman released")
    arm(console)
    httpx.post(server.http + "/api/estop", headers=_auth(token)).raise_for_status()
    console.wait_for(lambda s: s["mode"] == "estop")
    httpx.post(server.http + "/api/estop/reset", headers=_auth(token)).raise_for_status()
    arm(console)
    console.set_input(deadman=True, zoom=-1.0)  # teach closer here
    time.sleep(1.5)
    console.set_input(deadman=True, y=0.6)
    time.sleep(1.0)
    console.set_input(deadman=True, zoom=1.0)  # and farther there
    time.sleep(1.5)
    console.set_input(deadman=True)
    time.sleep(1.0)  # the last corrections committed
    assert console.state["recording"]["file"] is not None and console.state["recording"]["dropped"] == 0
    console.send_raw('{"type": "release_control"}')
    listing: list[dict] = []

    def finished() -> bool:
        listing[:] = httpx.get(server.http + "/api/recordings", headers=_auth(token)).json()
        return len(listing) == 1 and listing[0]["finished"]

    _wait(finished)
    console.close()
    answer = httpx.get(server.http + f"/api/recordings/{listing[0]['id']}", headers=_auth(token))
    assert answer.status_code == 200 and answer.headers["content-type"] == "application/octet-stream"
    assert len(answer.content) == listing[0]["bytes"]
    path = folder / "downloaded.mcap"
    path.write_bytes(answer.content)
    yield server, path
    server.stop()


class JsonDecoderFactory(McapDecoderFactory):
    """JSON messages, as Foxglove reads them."""

    def decoder_for(self, message_encoding: str, schema):
        return json.loads if message_encoding == "json" else None


def _messages(path: Path) -> list[tuple[str, Message, object]]:
    with open(path, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory(), JsonDecoderFactory()])
        return [(c.topic, message, decoded) for _, c, message, decoded in reader.iter_decoded_messages()]


def test_the_recording_has_its_topics_with_foxglove_schemas(recorded) -> None:
    _, path = recorded
    with open(path, "rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    found = {}
    for channel in summary.channels.values():
        schema = summary.schemas[channel.schema_id]
        found[channel.topic] = (schema.name, schema.encoding, channel.message_encoding)
        if schema.encoding == "protobuf":  # Foxglove's published descriptors, as the SDK has them
            published = {"foxglove.FrameTransforms": FrameTransforms, "foxglove.Log": Log}[schema.name]
            assert schema.data == bytes(published.get_schema().data)
    assert found == TOPICS
    counts = summary.statistics.channel_message_counts
    assert all(counts.get(channel_id, 0) > 0 for channel_id in summary.channels)
    assert summary.chunk_indexes and {c.compression for c in summary.chunk_indexes} == {"zstd"}


def test_every_tick_of_the_session_is_recorded_once(recorded) -> None:
    _, path = recorded
    ticks = [json.loads(m.data) for topic, m, _ in _messages(path) if topic == "/control/tick"]
    numbers = [t["tick"] for t in ticks]
    assert numbers == sorted(set(numbers))  # each once, in order
    assert len(numbers) >= 0.999 * (numbers[-1] - numbers[0] + 1)
    assert len(ticks) > 300  # over 3 s at 100 Hz
    first = ticks[0]
    assert first["operator"] == "admin" and len(first["fr"]["q"]) == 6 and len(first["gr"]["q"]) == 9
    assert {"running", "halted", "estop"} <= {t["mode"] for t in ticks}
    moved = [t for t in ticks if t["mode"] == "running"]
    assert max(abs(v) for t in moved for v in t["gr"]["commanded_velocity"]) > 0.01


def test_the_links_move_in_the_transforms_at_30_hz(recorded) -> None:
    _, path = recorded
    frames = [(m.log_time, decoded) for topic, m, decoded in _messages(path) if topic == "/tf"]
    fixed, moving = frames[0][1], frames[1:]  # the bodies on the world once, then the robots'
    assert {t.parent_frame_id for _, f in frames for t in f.transforms} == {"world"}
    fixed_names = {t.child_frame_id for t in fixed.transforms}
    moving_names = {t.child_frame_id for t in moving[0][1].transforms}
    assert fixed_names and not fixed_names & moving_names
    assert len(moving_names) > 10  # the links of both robots, the camera and the tool
    assert all({t.child_frame_id for t in f.transforms} == moving_names for _, f in moving)
    seconds = (moving[-1][0] - moving[0][0]) / 1e9
    assert 25 <= (len(moving) - 1) / seconds <= 35
    first = {t.child_frame_id: t.translation for t in moving[0][1].transforms}
    last = {t.child_frame_id: t.translation for t in moving[-1][1].transforms}
    assert any(abs(first[name].x - last[name].x) + abs(first[name].y - last[name].y) > 0.05 for name in first)


def test_inputs_and_events_are_recorded_in_order(recorded) -> None:
    _, path = recorded
    messages = _messages(path)
    seqs = [json.loads(m.data)["seq"] for topic, m, _ in messages if topic == "/control/input"]
    assert len(seqs) > 100 and seqs == sorted(seqs)
    events = [decoded.message for topic, _, decoded in messages if topic == "/events"]
    expected = [
        "halted: deadman released",
        "e-stop latched by admin",
        "e-stop reset by admin",
        "recording ends",
    ]
    positions = [next(i for i, text in enumerate(events) if text.startswith(e)) for e in expected]
    assert positions == sorted(positions), events
    assert "running" in events


def test_the_recording_stands_alone(recorded) -> None:
    _, path = recorded
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        attachments = {a.name for a in reader.iter_attachments()}
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    assert {"cell.toml", "floor_robot.urdf", "gantry_robot.urdf", "process_structure.urdf"} <= attachments
    session = metadata["session"]
    assert session["operator"] == "admin" and session["tool"] and session["start"]
    assert session["software"].startswith("learning-camera ")
    settings = json.loads(session["settings"])
    assert settings["control_rate_hz"] == 100.0 and "admin_password" not in settings
    assert metadata["session_end"]["ended_by"] == "control released"


def test_recordings_are_private_to_their_operator_and_ids_are_not_paths(recorded) -> None:
    server, _ = recorded
    admin = _auth(server.login())
    (item,) = httpx.get(server.http + "/api/recordings", headers=admin).json()
    httpx.post(
        server.http + "/api/operators",
        json={"name": "ada", "password": "ada-password-123", "role": "operator"},
        headers=admin,
    ).raise_for_status()
    ada = _auth(server.login("ada", "ada-password-123"))
    assert httpx.get(server.http + "/api/recordings", headers=ada).json() == []
    assert httpx.get(server.http + f"/api/recordings/{item['id']}", headers=ada).status_code == 403
    assert httpx.delete(server.http + f"/api/recordings/{item['id']}", headers=ada).status_code == 403
    assert httpx.get(server.http + f"/api/recordings/{item['id']}").status_code == 401
    for bad in ("..%2F..%2Fetc%2Fpasswd", "%2Fetc%2Fpasswd", "no-such-recording", "x" * 81):
        assert httpx.get(server.http + f"/api/recordings/{bad}", headers=admin).status_code in (404, 422), bad
    assert httpx.delete(server.http + f"/api/recordings/{item['id']}", headers=admin).status_code == 204
    assert httpx.get(server.http + "/api/recordings", headers=admin).json() == []
    assert httpx.get(server.http + f"/api/recordings/{item['id']}", headers=admin).status_code == 404


def test_a_killed_service_loses_at_most_a_second_and_finishes_the_file_at_the_next_start(tmp_path) -> None:
    data = tmp_path / "data"
    server = start_server(data, own_group=True)
    console = ConsoleSocket(server.ws, token=server.login())
    console.wait_for(lambda s: s["controller"])
    arm(console)
    console.set_input(deadman=True, x=0.5)
    time.sleep(3.0)
    last_tick = console.state["tick"]
    os.killpg(server.process.pid, signal.SIGKILL)  # the web server and the control process
    killed_at = time.time_ns()
    server.process.wait()
    console.abort()
    (path,) = (data / "recordings").glob("*.mcap")
    assert not is_finished(path)
    ticks = []
    with open(path, "rb") as stream:
        try:
            for record in StreamReader(stream).records:
                if isinstance(record, Message) and record.channel_id == 1:  # the ticks' channel
                    ticks.append((record.log_time, json.loads(record.data)["tick"]))
        except Exception:  # the killed file ends mid-record: what came before counts
            pass
    assert ticks, "nothing was flushed"
    assert killed_at - ticks[-1][0] <= 1.3e9  # at most a second (and a little scheduling) lost
    assert last_tick - ticks[-1][1] <= 130  # ticks at 100 Hz
    again = start_server(data)
    try:
        assert is_finished(path)
        with open(path, "rb") as stream:
            reader = make_reader(stream)
            summary = reader.get_summary()
            metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        assert summary is not None and summary.statistics.message_count >= len(ticks)
        assert metadata["session_end"]["ended_by"].startswith("interrupted")
        (item,) = httpx.get(again.http + "/api/recordings", headers=_auth(again.login())).json()
        assert item["finished"] and item["end"]
    finally:
        again.stop()


def _replay(path: Path) -> tuple[int, dict | str]:
    done = subprocess.run(
        [sys.executable, "-m", "app", "replay", str(path), "--json"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    try:
        return done.returncode, json.loads(done.stdout)
    except ValueError:
        return done.returncode, done.stdout + done.stderr


def test_the_corrections_are_the_sessions_correction_log_and_replay_to_the_stored_memory(recorded) -> None:
    server, path = recorded
    admin = _auth(server.login())
    recorded_corrections = [
        decoded for topic, _, decoded in _messages(path) if topic == "/learning/correction"
    ]
    assert len(recorded_corrections) >= 2  # taught at two places
    with open(path, "rb") as stream:
        attachments = {
            a.name: json.loads(a.data)
            for a in make_reader(stream).iter_attachments()
            if a.name.endswith(".json")
        }
    start, end = attachments["memory-start.json"], attachments["memory-end.json"]
    log = httpx.get(server.http + "/api/corrections", params={"limit": 1000}, headers=admin).json()["items"]
    in_session = sorted(
        (c for c in log if start["revision"] < c["memory_revision"] <= end["revision"]),
        key=lambda c: c["memory_revision"],
    )
    assert [c["memory_revision"] for c in in_session] == [c["revision"] for c in recorded_corrections]
    for logged, kept in zip(in_session, recorded_corrections, strict=True):
        assert logged["position"] == pytest.approx(kept["position"], abs=1e-12)
        assert logged["error"] == pytest.approx(kept["zoom_error"] or 0.0, abs=1e-12)
    code, result = _replay(path)
    assert code == 0 and isinstance(result, dict) and result["matches"], result
    assert result["corrections"] == len(recorded_corrections) and result["max_difference"] <= 1e-9
    # Each correction moved the memory where it was given, but the first of an empty memory:
    # M-RAN grows a unit only once its windowed RMS error is over e_rms_min.
    assert sum(abs(r["zoom_moved"]) > 0 for r in result["residuals"]) >= len(result["residuals"]) - 1
    tool = json.loads(next(m.data for topic, m, _ in _messages(path) if topic == "/control/tick"))["tool"]
    stored = httpx.get(server.http + f"/api/preferences/admin/{tool}", headers=admin).json()
    assert stored["revision"] == end["revision"] and stored["network"] == end["state"]


@pytest.mark.parametrize("damage", ["truncated", "garbage", "missing"])
def test_replay_of_a_file_that_is_not_a_recording_is_a_clear_error(recorded, tmp_path, damage) -> None:
    _, path = recorded
    broken = tmp_path / "broken.mcap"
    if damage == "truncated":
        broken.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    elif damage == "garbage":
        broken.write_bytes(b"\x89MCAP0\r\n" + os.urandom(5000))
    code, result = _replay(broken)
    assert code == 2 and isinstance(result, str)
    assert result.startswith("learning-camera replay: ") and "Traceback" not in result


def test_the_playback_draws_the_tool_where_the_session_recorded_it(recorded) -> None:
    """The scene of ``replay --scene``, built from the recording's own URDFs and cell file,
    puts the tool point where the control loop measured it at every time looked at."""
    _, path = recorded
    session = read_session(path)
    assert session.duration_s > 5.0 and len(session.ticks) > 5.0 * 50
    texts = [event.text for event in session.events]
    assert any("e-stop" in text for text in texts) and any("deadman released" in text for text in texts)
    playback = SessionPlayback(session, clock=lambda: 0.0)
    playback.start()
    try:
        for share in (0.0, 0.2, 0.4, 0.6, 0.8, 1.0):
            playback.seek(share * session.duration_s)
            playback.step()
            tick = playback.drawn
            assert tick is session.tick_at(share * session.duration_s)
            drawn = playback.tool_body.tool_point()
            assert float(np.linalg.norm(drawn - tick.tool_position)) < 1e-3, (
                share,
                drawn,
                tick.tool_position,
            )
    finally:
        playback.stop()


def test_replay_scene_serves_the_playback_until_it_is_stopped(recorded) -> None:
    _, path = recorded
    process = subprocess.Popen(
        [sys.executable, "-m", "app", "replay", str(path), "--scene", "--port", "0", "--speed", "5"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert process.stdout is not None
        line = process.stdout.readline()
        assert line.startswith("playing ") and "at 5x on http://127.0.0.1:" in line, line
        url = line.split(" on ")[1].split()[0]
        page = httpx.get(url, timeout=10.0)
        assert page.status_code == 200 and "<html" in page.text.lower()
        process.send_signal(signal.SIGTERM)
        assert process.wait(timeout=20) == 0
    finally:
        if process.poll() is None:
            process.kill()


@pytest.mark.parametrize(
    "arguments, says",
    [
        (["--scene", "--host", "0.0.0.0"], "loopback only"),
        (["--scene", "--speed", "nan"], "speed must be"),
    ],
)
def test_replay_scene_refuses_what_it_cannot_do_clearly(recorded, arguments, says) -> None:
    _, path = recorded
    done = subprocess.run(
        [sys.executable, "-m", "app", "replay", str(path), *arguments],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2 and says in done.stdout and "Traceback" not in done.stdout + done.stderr


def test_replay_scene_of_a_broken_file_is_a_clear_error(tmp_path) -> None:
    broken = tmp_path / "broken.mcap"
    broken.write_bytes(b"\x89MCAP0\r\n" + os.urandom(5000))
    done = subprocess.run(
        [sys.executable, "-m", "app", "replay", str(broken), "--scene"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2 and done.stdout.startswith("learning-camera replay: cannot read")
    assert "Traceback" not in done.stdout + done.stderr
