"""A small session recording written with the recorder's own file and topics, for playback tests.

Two seconds at 100 Hz: the GR's gantry runs +0.2 m in x and the FR's A1 turns 0.3 rad, both
linearly; the cell halts from 0.5 s to 1.0 s. Events: the halt and the resumption, and an
e-stop's reset at 1.5 s. The cell's files are attached as the service attaches them.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import orjson

from app.kinematics.cell_description import load_cell_description
from app.recording import topics
from app.recording.session_file import SessionFile
from app.resources import ROBOTS_DIR

TICKS = 200
PERIOD_S = 0.01  # [s]
GANTRY_RUN_M = 0.2
A1_TURN_RAD = 0.3
EVENTS = (
    (0.5, "warning", "halted: deadman released"),
    (1.0, "info", "running"),
    (1.5, "info", "e-stop reset by admin"),
)


def joints_at(time_s: float) -> tuple[np.ndarray, np.ndarray]:
    """The recording's FR and GR joints at ``time_s`` [s] since its first tick."""
    description = load_cell_description()
    fr = np.array(description.fr_ready, dtype=float)
    gr = np.array(description.gr_home, dtype=float)
    share = time_s / ((TICKS - 1) * PERIOD_S)
    fr[0] += A1_TURN_RAD * share
    gr[0] += GANTRY_RUN_M * share
    return fr, gr


def write_recording(path: Path, ticks: int = TICKS) -> Path:
    """Write the recording to ``path`` (finished, with summary and index); returns ``path``."""
    start_ns = time.time_ns()
    attachments = {
        name: (ROBOTS_DIR / name).read_bytes()
        for name in ("cell.toml", "floor_robot.urdf", "gantry_robot.urdf", "process_structure.urdf")
    }
    file = SessionFile(
        path, {"operator": "alice", "tool": "inspection_probe", "start": "2026-12-23T10:00:00Z"}, attachments
    )
    pending = list(EVENTS)
    for index in range(ticks):
        time_s = index * PERIOD_S
        time_ns = start_ns + round(time_s * 1e9)
        while pending and pending[0][0] <= time_s:
            at, level, text = pending.pop(0)
            file.write(topics.EVENTS, start_ns + round(at * 1e9), topics.log_message(time_ns, level, text))
        fr, gr = joints_at(time_s)
        halted = 0.5 <= time_s < 1.0
        tick = {
            "tick": index,
            "time": time_s,
            "operator": "alice",
            "tool": "inspection_probe",
            "mode": "halted" if halted else "running",
            "halt_reason": "deadman released" if halted else None,
            "fr": {"q": fr.tolist()},
            "gr": {"q": gr.tolist()},
            "tool_position": [1.0 + time_s, 0.0, 1.0],
            "zoom": {
                "commanded": 0.8,
                "measured": 0.75 + 0.01 * time_s,
                "desired": 0.8,
                "learned_offset": 0.05,
            },
            "visibility": {"visible": not halted, "clearance_m": 0.3},
        }
        file.write(topics.TICKS, time_ns, orjson.dumps(tick))
    file.finish({"end": "2026-12-23T10:00:02Z", "ended_by": "control released"})
    return path
