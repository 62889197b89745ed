"""The folder of recordings: what is in it, finishing files a crash left open, retention.

A recording's id is its file name without ``.mcap``; only names this service makes
(:func:`new_recording_id`) are ids, so that no request can name a path outside the folder.
A file without MCAP's closing magic is unfinished: the recording in progress, or one that
a crash (kill -9, power loss) interrupted. :func:`finish_unfinished` rewrites each of the
latter with what it holds up to its last complete record, its summary and footer.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import os
import re
import time
from collections.abc import Iterator
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Attachment, Channel, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

log = logging.getLogger(__name__)
MAGIC = b"\x89MCAP0\r\n"
SUFFIX = ".mcap"
VIDEO_FOLDER = "video"  # the sessions' camera videos, by the same ids (app.recording.video_file)
_ID = re.compile(r"^[0-9]{8}T[0-9]{6}-[0-9]{6}-[0-9a-f]{8}$")


def new_recording_id(now: datetime | None = None) -> str:
    """A fresh id: the UTC start time and a random part (sorts by start)."""
    now = now or datetime.now(UTC)
    return f"{now:%Y%m%dT%H%M%S-%f}-{os.urandom(4).hex()}"


def recording_path(folder: Path, recording_id: str) -> Path | None:
    """The file of ``recording_id``, or None if that is not an id or no such file exists."""
    if not _ID.fullmatch(recording_id):
        return None
    path = folder / f"{recording_id}{SUFFIX}"
    return path if path.is_file() else None


def is_finished(path: Path) -> bool:
    """Whether the file ends with MCAP's footer and closing magic."""
    try:
        with open(path, "rb") as stream:
            stream.seek(0, os.SEEK_END)
            if stream.tell() < 2 * len(MAGIC):
                return False
            stream.seek(-len(MAGIC), os.SEEK_END)
            return stream.read(len(MAGIC)) == MAGIC
    except OSError:
        return False


@dataclass(frozen=True)
class RecordingInfo:
    """One recording as a listing shows it."""

    id: str
    operator: str
    tool: str
    start: str  # ISO 8601, UTC
    end: str | None  # None while recording (or for a file a crash left unfinished)
    bytes: int
    finished: bool
    video_bytes: int | None = None  # the session's camera video file (None: none)


def _records(path: Path) -> Iterator[object]:
    """The records of a file from its start, up to the last complete one."""
    with open(path, "rb") as stream:
        reader = StreamReader(stream, skip_magic=False)
        try:
            yield from reader.records
        except (McapError, EOFError, ValueError, OSError) as error:
            log.debug("%s ends in an incomplete record: %s", path.name, error)
        except Exception as error:  # a truncated chunk may fail anywhere in the decoder
            log.debug("%s ends in an unreadable record: %s", path.name, error)


def _metadata(path: Path, finished: bool) -> dict[str, dict[str, str]]:
    if finished:
        with open(path, "rb") as stream:
            return {m.name: dict(m.metadata) for m in make_reader(stream).iter_metadata()}
    for record in _records(path):
        if isinstance(record, Metadata) and record.name == "session":
            return {"session": dict(record.metadata)}
    return {}


def describe(path: Path) -> RecordingInfo | None:
    """The listing entry of one file, None if it is not a readable recording."""
    finished = is_finished(path)
    try:
        metadata = _metadata(path, finished)
        size = path.stat().st_size
    except (OSError, McapError, ValueError) as error:
        log.warning("skipped the unreadable recording %s: %s", path.name, error)
        return None
    session = metadata.get("session")
    if session is None:
        return None
    end = metadata.get("session_end", {}).get("end")
    return RecordingInfo(
        path.stem,
        session.get("operator", ""),
        session.get("tool", ""),
        session.get("start", ""),
        end,
        size,
        finished,
    )


def list_recordings(folder: Path) -> list[RecordingInfo]:
    """Every recording in ``folder``, oldest first."""
    if not folder.is_dir():
        return []
    found = []
    for path in sorted(folder.glob(f"*{SUFFIX}")):
        if _ID.fullmatch(path.stem) and (info := describe(path)) is not None:
            video = folder / VIDEO_FOLDER / path.name
            with contextlib.suppress(OSError):
                info = dataclasses.replace(info, video_bytes=video.stat().st_size)
            found.append(info)
    return found


def finish_unfinished(folder: Path) -> list[str]:
    """Finish every file a crash left without its summary; returns their ids.

    Call it before recording anew (no file of this service is open then).
    """
    done = []
    for path in sorted(folder.glob(f"*{SUFFIX}")) if folder.is_dir() else []:
        if not _ID.fullmatch(path.stem) or is_finished(path):
            continue
        try:
            _rewrite_finished(path)
        except OSError as error:
            log.error("could not finish the interrupted recording %s: %s", path.name, error)
            continue
        log.warning("finished the recording %s, interrupted before it was closed", path.name)
        done.append(path.stem)
    return done


def _rewrite_finished(path: Path) -> None:
    """Copy what ``path`` holds into a finished file and put it in its place."""
    partial = path.with_suffix(".finishing")
    schemas: dict[int, int] = {}
    channels: dict[int, int] = {}
    last_time = 0
    with open(partial, "wb") as stream:
        writer = Writer(stream, compression=CompressionType.ZSTD)
        started = False
        for record in _records(path):
            if isinstance(record, Header):
                writer.start(profile=record.profile, library=record.library)
                started = True
            elif not started:
                break
            elif isinstance(record, Schema):
                schemas[record.id] = writer.register_schema(record.name, record.encoding, record.data)
            elif isinstance(record, Channel) and record.schema_id in schemas:
                channels[record.id] = writer.register_channel(
                    record.topic, record.message_encoding, schemas[record.schema_id], dict(record.metadata)
                )
            elif isinstance(record, Message) and record.channel_id in channels:
                writer.add_message(
                    channels[record.channel_id],
                    record.log_time,
                    record.data,
                    record.publish_time,
                    record.sequence,
                )
                last_time = max(last_time, record.log_time)
            elif isinstance(record, Attachment):
                writer.add_attachment(
                    record.create_time, record.log_time, record.name, record.media_type, record.data
                )
            elif isinstance(record, Metadata):
                writer.add_metadata(record.name, dict(record.metadata))
        if not started:
            writer.start(profile="", library="learning-camera")
        end = datetime.fromtimestamp(last_time / 1e9, UTC).isoformat() if last_time else None
        writer.add_metadata(
            "session_end",
            {"end": end or "", "ended_by": "interrupted: finished at the next start"},
        )
        writer.finish()
    os.replace(partial, path)


def enforce_retention(
    folder: Path, max_bytes: float, max_days: float | None, keep: Path | None = None
) -> list[str]:
    """Delete the oldest recordings until the folder holds at most ``max_bytes`` and none is
    older than ``max_days``; never ``keep`` (the open one). Returns the ids deleted."""
    if not folder.is_dir():
        return []
    files = sorted(p for p in folder.glob(f"*{SUFFIX}") if _ID.fullmatch(p.stem))
    videos = folder / VIDEO_FOLDER
    # A session's camera video counts with it and goes with it; one without a session goes.
    for orphan in sorted(videos.glob(f"*{SUFFIX}")) if videos.is_dir() else []:
        if (
            _ID.fullmatch(orphan.stem)
            and not (folder / orphan.name).exists()
            and (keep is None or orphan.name != keep.name)
        ):
            with contextlib.suppress(FileNotFoundError):
                orphan.unlink()
    sizes = {p: p.stat().st_size + _size(videos / p.name) for p in files}
    total = sum(sizes.values())
    oldest_allowed = time.time() - max_days * 86400.0 if max_days is not None else None
    deleted = []
    for path in files:
        if path == keep:
            continue
        too_old = oldest_allowed is not None and path.stat().st_mtime < oldest_allowed
        if total <= max_bytes and not too_old:
            continue
        for doomed in (path, videos / path.name):
            with contextlib.suppress(FileNotFoundError):
                doomed.unlink()
        total -= sizes[path]
        deleted.append(path.stem)
        log.info("deleted the recording %s (retention)", path.stem)
    return deleted


def _size(path: Path) -> int:
    """A file's size [bytes], 0 when there is none."""
    try:
        return path.stat().st_size
    except OSError:
        return 0
