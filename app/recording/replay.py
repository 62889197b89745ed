"""``learning-camera replay FILE``: does a recording's learning add up to its memory?

A recording holds the memory of its session's operator and tool as stored when the
session began (``memory-start.json``), every correction committed during the session with
the revision it produced (``/learning/correction``), and the memory as last committed in
the session (``memory-end.json``). Replay runs the corrections, in revision order, through
Algorithm 1's training (``PreferenceNetworks.learn_error``, as the memory sync commits
them) from the start memory, and compares the result with the end memory: every number of
the networks' states within ``TOLERANCE``. Per correction it reports the error trained and
how far the training moved the memory's zoom at the correction's position.

A gap in the revisions (another cell taught the same memory during the session, on a
shared database) is reported: that cell's corrections are not in this recording.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.exceptions import McapError
from mcap.reader import make_reader

from app.learning import MRANError
from app.learning.preference_networks import PreferenceNetworks
from app.recording import topics

TOLERANCE = 1e-9


class ReplayError(Exception):
    """The file is not a recording replay can read (corrupt, truncated, no memories)."""


@dataclass
class ReplayResult:
    """What a replay found."""

    corrections: int
    start_revision: int
    end_revision: int
    matches: bool
    max_difference: float
    gaps: list[tuple[int, int]] = field(default_factory=list)  # revisions missing (first, last)
    residuals: list[dict[str, Any]] = field(default_factory=list)

    def as_json(self) -> dict[str, Any]:
        """The result as JSON-ready values."""
        return {
            "corrections": self.corrections,
            "start_revision": self.start_revision,
            "end_revision": self.end_revision,
            "matches": self.matches,
            "max_difference": self.max_difference,
            "tolerance": TOLERANCE,
            "gaps": [list(g) for g in self.gaps],
            "residuals": self.residuals,
        }


def _read(path: Path) -> tuple[dict[str, Any], dict[str, Any], list[dict[str, Any]]]:
    try:
        with open(path, "rb") as stream:
            reader = make_reader(stream)
            if reader.get_summary() is None:
                raise ReplayError(f"{path} has no summary: not a finished recording")
            attachments = {a.name: a.data for a in reader.iter_attachments()}
            corrections = [
                json.loads(message.data)
                for _, _, message in reader.iter_messages(topics=[topics.CORRECTIONS])
            ]
    except (OSError, McapError, ValueError, EOFError) as error:
        raise ReplayError(f"cannot read {path}: {error}") from None
    except ReplayError:
        raise
    except Exception as error:  # a corrupt file can fail anywhere in the decoders
        raise ReplayError(f"cannot read {path}: {type(error).__name__}: {error}") from None
    try:
        start = json.loads(attachments[topics.MEMORY_START])
        end = json.loads(attachments[topics.MEMORY_END])
    except KeyError as error:
        raise ReplayError(f"{path} does not hold the memory attachment {error}") from None
    except ValueError as error:
        raise ReplayError(f"{path} holds an unreadable memory attachment: {error}") from None
    return start, end, corrections


def _numbers(value: Any, prefix: str = "") -> dict[str, float | str | None]:
    """Every leaf of a JSON value by its path (numbers as floats)."""
    if isinstance(value, dict):
        out: dict[str, float | str | None] = {}
        for key in value:
            out.update(_numbers(value[key], f"{prefix}/{key}"))
        return out
    if isinstance(value, list):
        out = {}
        for index, item in enumerate(value):
            out.update(_numbers(item, f"{prefix}/{index}"))
        return out
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return {prefix: value}  # a bool, a string or null: compared by ==
    return {prefix: float(value)}


def _difference(a: Any, b: Any) -> float:
    """The largest difference between two states' numbers (inf if their shapes differ)."""
    left, right = _numbers(a), _numbers(b)
    if left.keys() != right.keys():
        return math.inf
    worst = 0.0
    for key, x in left.items():
        y = right[key]
        if isinstance(x, float) and isinstance(y, float):
            worst = max(worst, abs(x - y))
        elif x != y:
            return math.inf
    return worst


def replay(path: Path) -> ReplayResult:
    """Replay the recording at ``path`` (raises :class:`ReplayError`)."""
    start, end, corrections = _read(path)
    try:
        net = PreferenceNetworks.from_state(start["state"])
        start_revision, end_revision = int(start["revision"]), int(end["revision"])
    except (MRANError, KeyError, TypeError, ValueError) as error:
        raise ReplayError(f"{path}: the start memory is not usable: {error}") from None
    chosen = sorted(
        (c for c in corrections if start_revision < int(c["revision"]) <= end_revision),
        key=lambda c: int(c["revision"]),
    )
    gaps, expected = [], start_revision + 1
    residuals = []
    for correction in chosen:
        revision = int(correction["revision"])
        if revision > expected:
            gaps.append((expected, revision - 1))
        expected = revision + 1
        position = [float(v) for v in correction["position"]]
        before = net.predict_one(position)
        try:
            net.learn_error(
                position,
                correction["zoom_error"],
                azimuth=correction["azimuth_error"],
                elevation=correction["elevation_error"],
            )
        except (MRANError, TypeError, ValueError) as error:
            raise ReplayError(f"{path}: correction {revision} cannot be replayed: {error}") from None
        residuals.append(
            {
                "revision": revision,
                "zoom_error": correction["zoom_error"],
                "zoom_moved": net.predict_one(position) - before,
            }
        )
    if expected <= end_revision:
        gaps.append((expected, end_revision))
    difference = _difference(net.to_state(), end["state"])
    return ReplayResult(
        corrections=len(chosen),
        start_revision=start_revision,
        end_revision=end_revision,
        matches=difference <= TOLERANCE and not gaps,
        max_difference=difference,
        gaps=gaps,
        residuals=residuals,
    )
