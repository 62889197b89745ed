"""What a session recording holds: its topics, their schemas and how each sample is encoded.

Foxglove's own schemas where one fits, encoded with the Foxglove SDK (protobuf, its
published ``foxglove.*`` descriptors), so that Foxglove and Lichtblick open a recording
without plugins: the links' poses as ``foxglove.FrameTransforms`` on ``/tf`` and events as
``foxglove.Log`` on ``/events``. The control ticks, the joystick input and the learning
corrections have no Foxglove schema; they are JSON with a JSON Schema of their own
(``lcp.ControlTick``, ``lcp.JoystickInput``, ``lcp.Correction``), which Foxglove plots and
tabulates as they are. The memory at the session's start and end are attachments
(:data:`MEMORY_START`, :data:`MEMORY_END`: ``{"revision", "state"}``), for replay.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

from foxglove.messages import (
    FrameTransform,
    FrameTransforms,
    Log,
    LogLevel,
    Quaternion,
    Timestamp,
    Vector3,
)

TICKS = "/control/tick"
INPUT = "/control/input"
CORRECTIONS = "/learning/correction"
TRANSFORMS = "/tf"
EVENTS = "/events"

MEMORY_START = "memory-start.json"
MEMORY_END = "memory-end.json"

_VECTOR = {"type": "array", "items": {"type": "number"}}
_PAIR = {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2}

TICK_SCHEMA = {
    "title": "lcp.ControlTick",
    "description": "One control tick: both robots, the camera, the zoom, the view and safety",
    "type": "object",
    "properties": {
        "tick": {"type": "integer"},
        "time": {"type": "number", "description": "[s] since the control loop started"},
        "operator": {"type": "string"},
        "tool": {"type": "string"},
        "mode": {"type": "string", "enum": ["running", "halted", "estop"]},
        "halt_reason": {"type": ["string", "null"]},
        "seq_ack": {"type": "integer", "description": "the last input applied"},
        "fr": {
            "type": "object",
            "properties": {"q": _VECTOR, "commanded_q": _VECTOR, "commanded_velocity": _VECTOR},
        },
        "gr": {
            "type": "object",
            "properties": {"q": _VECTOR, "commanded_q": _VECTOR, "commanded_velocity": _VECTOR},
        },
        "tool_position": _VECTOR,
        "camera": {"type": "object", "properties": {"position": _VECTOR, "direction": _VECTOR}},
        "zoom": {
            "type": "object",
            "description": "[m]",
            "properties": {
                "commanded": {"type": "number"},
                "measured": {"type": "number"},
                "desired": {"type": "number"},
                "learned_offset": {"type": "number"},
            },
        },
        "viewpoint": {
            "type": "object",
            "description": "(azimuth, elevation) offsets [rad]",
            "properties": {"learned": _PAIR, "commanded": _PAIR, "applied": _PAIR},
        },
        "visibility": {
            "type": "object",
            "properties": {"visible": {"type": "boolean"}, "clearance_m": {"type": "number"}},
        },
        "clearance_m": {
            "type": "object",
            "properties": {"fr": {"type": "number"}, "gr": {"type": "number"}},
        },
        "trained": {"type": "boolean", "description": "the memory was trained this tick"},
        "late_ticks": {"type": "integer"},
        "compute_ms": {"type": "number"},
    },
}

INPUT_SCHEMA = {
    "title": "lcp.JoystickInput",
    "description": "An input message of the console in control, as the control core received it",
    "type": "object",
    "properties": {
        "seq": {"type": "integer"},
        "deadman": {"type": "boolean"},
        "axes": {"type": "object", "additionalProperties": {"type": "number"}},
        "received_at": {"type": "number", "description": "[s] monotonic clock of the service"},
        "video_age_ms": {
            "type": ["number", "null"],
            "description": "[ms] the console's camera video, how old (null: none shown)",
        },
    },
}


CORRECTION_SCHEMA = {
    "title": "lcp.Correction",
    "description": "A learning correction as committed to the memory, with the revision it made",
    "type": "object",
    "properties": {
        "revision": {"type": "integer", "description": "the memory revision this correction produced"},
        "position": _VECTOR,
        "joystick": {"type": "number"},
        "zoom_error": {"type": ["number", "null"], "description": "[m] err trained (null: not)"},
        "azimuth_error": {"type": ["number", "null"], "description": "[rad]"},
        "elevation_error": {"type": ["number", "null"], "description": "[rad]"},
        "time": {"type": "string", "description": "ISO 8601, UTC"},
    },
}


@dataclass(frozen=True)
class Topic:
    """One channel of a recording: its schema (name, encoding, data) and message encoding."""

    name: str
    schema_name: str
    schema_encoding: str
    schema_data: bytes
    message_encoding: str


def _json_topic(name: str, schema: dict) -> Topic:
    return Topic(name, schema["title"], "jsonschema", json.dumps(schema).encode(), "json")


def foxglove_topic(name: str, message: type) -> Topic:
    """A protobuf channel of one of the Foxglove SDK's message types."""
    schema = message.get_schema()  # type: ignore[attr-defined]  # the SDK's classes carry it
    return Topic(name, schema.name, schema.encoding, bytes(schema.data), "protobuf")


TOPICS = (
    _json_topic(TICKS, TICK_SCHEMA),
    _json_topic(INPUT, INPUT_SCHEMA),
    _json_topic(CORRECTIONS, CORRECTION_SCHEMA),
    foxglove_topic(TRANSFORMS, FrameTransforms),
    foxglove_topic(EVENTS, Log),
)


def timestamp(time_ns: int) -> Timestamp:
    """A Foxglove timestamp of ``time_ns`` [ns] since the Unix epoch."""
    return Timestamp(sec=time_ns // 1_000_000_000, nsec=time_ns % 1_000_000_000)


def transforms_message(time_ns: int, poses: list[tuple[str, list[float], list[float]]]) -> bytes:
    """``foxglove.FrameTransforms`` of (child frame, translation [m], quaternion xyzw) in world."""
    stamp = timestamp(time_ns)
    return FrameTransforms(
        transforms=[
            FrameTransform(
                timestamp=stamp,
                parent_frame_id="world",
                child_frame_id=frame,
                translation=Vector3(x=t[0], y=t[1], z=t[2]),
                rotation=Quaternion(x=r[0], y=r[1], z=r[2], w=r[3]),
            )
            for frame, t, r in poses
        ]
    ).encode()


LEVELS = {"info": LogLevel.Info, "warning": LogLevel.Warning, "error": LogLevel.Error}


def log_message(time_ns: int, level: str, text: str) -> bytes:
    """``foxglove.Log`` of one event (``level``: info, warning or error)."""
    return Log(
        timestamp=timestamp(time_ns), level=LEVELS[level], message=text, name="learning-camera"
    ).encode()
