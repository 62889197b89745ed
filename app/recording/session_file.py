"""One session's MCAP file as it is written: zstd chunks, flushed at least once a second.

The file is written in place under its final name; until :meth:`SessionFile.finish` it has
no summary or footer, and what was flushed reads back with a streaming reader (a kill -9
loses at most the last second). :mod:`app.recording.recordings_folder` finishes such a file
at the next start. The header's metadata record ``session`` (operator, tool, cell,
software version, settings, start) comes first, so that a listing reads it without the
summary; ``session_end`` is added when the session ends.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import BinaryIO

from mcap.writer import CompressionType, Writer

from app.recording.topics import TOPICS, Topic

PROFILE = ""  # no ROS profile: Foxglove's own and JSON schemas
FLUSH_INTERVAL_S = 1.0  # [s] a chunk is closed and written at least this often
CHUNK_BYTES = 1024 * 1024  # [bytes] or when it reaches this size


class SessionFile:
    """An open recording; every method is called from the recorder's writer thread only."""

    def __init__(
        self,
        path: Path,
        metadata: dict[str, str],
        attachments: dict[str, bytes],
        topics: tuple[Topic, ...] = TOPICS,
    ) -> None:
        self.path = path
        # "x": never overwrite another recording; the file lives until finish() or abandon().
        self._stream: BinaryIO = open(path, "xb")  # noqa: SIM115
        self._writer = Writer(self._stream, chunk_size=CHUNK_BYTES, compression=CompressionType.ZSTD)
        self._writer.start(profile=PROFILE, library="learning-camera")
        self._writer.add_metadata("session", metadata)
        self.channels: dict[str, int] = {}
        for topic in topics:
            schema = self._writer.register_schema(topic.schema_name, topic.schema_encoding, topic.schema_data)
            self.channels[topic.name] = self._writer.register_channel(
                topic.name, topic.message_encoding, schema
            )
        now = time.time_ns()
        for name, data in attachments.items():
            self._writer.add_attachment(now, now, name, "application/octet-stream", data)
        self._writer.flush()
        self._flushed_at = time.monotonic()
        self._bytes = self._stream.tell()  # read by other threads: an int, set after each flush
        self.messages = 0

    def write(self, topic: str, time_ns: int, data: bytes) -> None:
        """Add one message (``time_ns``: its log and publish time [ns since the epoch])."""
        self._writer.add_message(self.channels[topic], time_ns, data, time_ns, sequence=self.messages)
        self.messages += 1

    def attach(self, name: str, data: bytes) -> None:
        """Add an attachment (``name``: its file name)."""
        now = time.time_ns()
        self._writer.add_attachment(now, now, name, "application/json", data)

    def flush_if_due(self) -> None:
        """Close the chunk in progress and write it out if the last was a second ago."""
        if time.monotonic() - self._flushed_at >= FLUSH_INTERVAL_S:
            self._writer.flush()
            self._flushed_at = time.monotonic()
            self._bytes = self._stream.tell()

    @property
    def size(self) -> int:
        """Bytes in the file as of its last flush (safe to read from any thread)."""
        return self._bytes

    def finish(self, end: dict[str, str]) -> None:
        """Add the ``session_end`` metadata, the summary and the footer; close the file."""
        try:
            self._writer.add_metadata("session_end", end)
            self._writer.finish()
        finally:
            self._stream.close()

    def abandon(self) -> None:
        """Close the file as it is (after a write error); the next start finishes it."""
        self._stream.close()
