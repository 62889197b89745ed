"""The GR tool's recent path, as line segments fading from old (light) to new (dark)."""

from __future__ import annotations

from collections import deque

import numpy as np
import viser

TRAIL_SECONDS = 10.0  # [s] of tool positions kept
TRAIL_MIN_STEP_M = 0.002  # [m] a position closer than this to the last kept one is skipped
TRAIL_CAPACITY = 400  # segments drawn: one sample per scene update, 10 s at up to 40 Hz
OLD_RGB = np.array([215, 215, 235], dtype=float)
NEW_RGB = np.array([40, 40, 170], dtype=float)


class ToolTrail:
    """Tool positions of the last ``seconds``, drawn as one line-segments node."""

    def __init__(
        self,
        server: viser.ViserServer,
        name: str = "/tool_trail",
        seconds: float = TRAIL_SECONDS,
        min_step: float = TRAIL_MIN_STEP_M,
        capacity: int = TRAIL_CAPACITY,
    ):
        self.server = server
        self.name = name
        self.seconds = seconds  # [s]
        self.min_step = min_step  # [m]
        self.capacity = capacity  # segments drawn
        self._samples: deque[tuple[float, np.ndarray]] = deque(maxlen=capacity + 1)
        self._handle: viser.LineSegmentsHandle | None = None
        self._dirty = False
        self._visible = True

    def set_visible(self, visible: bool) -> None:
        """Show or hide the trail (it keeps recording while hidden)."""
        self._visible = visible
        if self._handle is not None:
            self._handle.visible = visible

    def add(self, time: float, position: np.ndarray) -> None:
        """Record the tool at ``position`` [m] at ``time`` [s] (monotonic); drops old samples."""
        position = np.asarray(position, dtype=float)
        if not self._samples or np.linalg.norm(position - self._samples[-1][1]) >= self.min_step:
            self._samples.append((time, position.copy()))
            self._dirty = True
        while self._samples and self._samples[0][0] < time - self.seconds:
            self._samples.popleft()
            self._dirty = True

    def clear(self) -> None:
        """Forget every position (the next :meth:`draw` removes the drawn trail)."""
        if self._samples:
            self._samples.clear()
            self._dirty = True

    def __len__(self) -> int:
        """Number of positions kept."""
        return len(self._samples)

    def segments(self) -> np.ndarray:
        """The trail as segments between consecutive positions (N−1, 2, 3) [m]."""
        points = np.array([p for _, p in self._samples]).reshape(-1, 3)
        return np.stack([points[:-1], points[1:]], axis=1)

    def draw(self) -> bool:
        """Send the trail if it changed since the last draw; returns whether it sent.

        The node always holds ``capacity`` segments, oldest first, padded at the old end
        with zero-length segments, so an update only replaces the points (the colours, a
        fade along the index, never change).
        """
        if not self._dirty:
            return False
        self._dirty = False
        segments = self.segments()[-self.capacity :]
        padded = np.empty((self.capacity, 2, 3), dtype=np.float32)  # what viser sends
        pad = self.capacity - segments.shape[0]
        first = (
            segments[0, 0] if segments.shape[0] else (self._samples[-1][1] if self._samples else np.zeros(3))
        )
        padded[:pad] = first
        padded[pad:] = segments
        if self._handle is None:
            age = np.linspace(0.0, 1.0, self.capacity + 1)
            colours = OLD_RGB + age[:, None] * (NEW_RGB - OLD_RGB)
            per_point = np.stack([colours[:-1], colours[1:]], axis=1).astype(np.uint8)
            self._handle = self.server.scene.add_line_segments(
                self.name, padded, per_point, thickness=0.006, visible=self._visible
            )
        else:
            self._handle.points = padded
        return True
