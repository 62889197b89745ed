"""One-time admissions: the only way a websocket gets into viser's server.

viser listens on loopback with no authentication of its own, so any local process could
connect to its port. The relay, having checked the browser's session, asks for an
admission (:meth:`SceneAdmissions.admit`) and presents its key in the
``X-Scene-Admission`` header of the websocket it opens to viser; the scene's connect
hook takes the key (:meth:`SceneAdmissions.take`) before viser reads a single message
of that client. A key is random (256 bits), used once, and expires after a few seconds;
a connection without a valid one is closed with 1008.
"""

from __future__ import annotations

import secrets
import threading
import time

from app.scene.scene_viewer import SceneViewer

ADMISSION_HEADER = "X-Scene-Admission"
ADMISSION_TTL_S = 10.0  # [s] from admit() to the websocket reaching viser
MAX_PENDING = 256  # admissions not yet taken; the oldest go first beyond this


class SceneAdmissions:
    """Admission keys waiting for their websocket; thread-safe (the relay admits on the
    web server's event loop, viser takes on its own thread)."""

    def __init__(self, ttl_s: float = ADMISSION_TTL_S) -> None:
        self.ttl_s = ttl_s  # [s]
        self._lock = threading.Lock()
        self._pending: dict[str, tuple[SceneViewer, float]] = {}  # key -> (viewer, expiry)

    def admit(self, viewer: SceneViewer) -> str:
        """A fresh key that lets one websocket in as ``viewer``."""
        key = secrets.token_urlsafe(32)
        now = time.monotonic()
        with self._lock:
            self._drop_expired(now)
            while len(self._pending) >= MAX_PENDING:
                self._pending.pop(next(iter(self._pending)))
            self._pending[key] = (viewer, now + self.ttl_s)
        return key

    def take(self, key: str | None) -> SceneViewer | None:
        """The viewer of ``key`` if it is pending and fresh (used up either way)."""
        if not key:
            return None
        with self._lock:
            found = self._pending.pop(key, None)
        if found is None or found[1] < time.monotonic():
            return None
        return found[0]

    def _drop_expired(self, now: float) -> None:
        for key in [k for k, (_, expiry) in self._pending.items() if expiry < now]:
            del self._pending[key]
