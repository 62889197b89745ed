"""Rate limit on failed logins: a sliding window per (name, client address)."""

from __future__ import annotations

import threading
import time
from collections import defaultdict, deque


class LoginLimiter:
    """At most ``max_failures`` failed logins per ``window`` seconds for one name and address."""

    def __init__(self, max_failures: int = 5, window: float = 60.0) -> None:
        self.max_failures = max_failures
        self.window = window  # [s]
        self._failures: dict[tuple[str, str], deque[float]] = defaultdict(deque)
        self._lock = threading.Lock()

    def _recent(self, key: tuple[str, str], now: float) -> deque[float]:
        failures = self._failures[key]
        while failures and now - failures[0] > self.window:
            failures.popleft()
        return failures

    def retry_after(self, name: str, address: str) -> float:
        """Seconds to wait before another try (0 when a try is allowed now)."""
        now = time.monotonic()
        with self._lock:
            failures = self._recent((name, address), now)
            if len(failures) < self.max_failures:
                return 0.0
            return max(0.0, self.window - (now - failures[0]))

    def failed(self, name: str, address: str) -> None:
        """Count a failed login."""
        with self._lock:
            self._failures[(name, address)].append(time.monotonic())

    def succeeded(self, name: str, address: str) -> None:
        """Forget the failures of a successful login."""
        with self._lock:
            self._failures.pop((name, address), None)
