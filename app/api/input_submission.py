"""Joystick input into the control loop, from either of a connection's two paths.

A console sends each input message on its websocket and, where its WebRTC peer is up, on
the peer's unordered ``input`` data channel too (:mod:`app.api.input_channels`). Whichever
copy arrives first is applied; the other, and any input older than one already applied,
is dropped without a word: on the unordered channel an older sample arriving late is the
normal case, not a client's error. (The websocket's own order is still checked, by its
reader: a websocket that goes back in ``seq`` is a client's bug and is refused.)
"""

from __future__ import annotations

import time

from app.api.connections import Connection
from app.api.messages import InputMessage
from app.loop.joystick import JoystickInput
from app.loop.safety import InputSample
from app.runtime.control_port import SubmitInput
from app.service import Service


def joystick_sample(message: InputMessage, received_at: float) -> InputSample:
    """The loop's sample of a validated input message, received at ``received_at`` [s]."""
    axes = message.axes
    joystick = JoystickInput(
        axes.x,
        axes.y,
        axes.z,
        axes.yaw,
        axes.zoom,
        message.deadman,
        pitch=axes.pitch,
        view_azimuth=axes.view_azimuth,
        view_elevation=axes.view_elevation,
    )
    video_age = message.video_age_ms / 1000.0 if message.video_age_ms is not None else None
    return InputSample(message.seq, joystick, received_at, video_age)


def submit_input(service: Service, connection: Connection, message: InputMessage) -> bool:
    """Hand the controlling ``connection``'s input to the loop unless a copy of it, or newer
    input, came first by either path; whether it was handed on."""
    if not connection.controller or message.seq <= connection.applied_seq:
        return False
    connection.applied_seq = message.seq
    connection.inputs_applied += 1
    service.control.send(SubmitInput(joystick_sample(message, time.monotonic())))
    return True
