"""Throttling of failed logins: growing delays per account, device cookies, a per-address cap.

What it follows: the OWASP Authentication Cheat Sheet (login throttling rather than a
hard lockout, which an attacker can use to lock the real user out) and OWASP's "Slow
Down Online Guessing Attacks with Device Cookies".

- **Per account, exponential back-off.** The first ``free_failures`` failures of an
  account cost nothing; each one after sets a back-off of ``base_delay`` · 2^(n − free),
  capped at ``max_delay`` (defaults: 5 free, then 1, 2, 4, … 60 s). During the back-off
  every attempt for the account is answered 429 with ``Retry-After``, whatever the
  password, so guessing is held to about one try a minute per account. A success ends
  the back-off; an hour without failures forgets them.
- **Device cookies, so that an attacker cannot lock the real operator out.** A
  successful login gets a random device token (a cookie). An attempt that presents a
  device token issued to that same account is not held by the account's back-off (nor
  by the address cap): it has a back-off of its own. So a guesser who keeps the account
  in back-off delays only the clients that never logged in as that operator; the
  operator's own browser logs in at once. (A fresh browser waits out the back-off.)
- **Per address, a cap.** At most ``address_failures`` failed logins per
  ``address_window`` from one client address, over all accounts (against spraying one
  password over many names); then 429 for that address, except for trusted devices. The
  address is the TCP peer, or the client a proxy of ``LCP_TRUSTED_PROXIES`` names; a
  client's own ``X-Forwarded-For`` is never believed (``app/cli.py``).
- **No race.** :meth:`LoginLimiter.attempt` counts the attempt as a failure before the
  password is checked and :meth:`LoginLimiter.succeeded` takes it back, so a burst of
  parallel guesses cannot all pass the check while the hashes are computed.

All state is in this process's memory (a restart forgets the failures and the device
tokens), in tables bounded to ``max_tracked`` entries each (the oldest go first), so
that guesses with random names cannot fill the memory.
"""

from __future__ import annotations

import threading
import time
from collections import OrderedDict, deque
from collections.abc import Callable
from dataclasses import dataclass

from app.accounts.tokens import new_token, token_digest

FORGET_AFTER = 3600.0  # [s] without a failure, after which an account's failures are forgotten


@dataclass
class _Backoff:
    """The failures of one account (or one device) and the back-off they set."""

    failures: int = 0
    until: float = 0.0  # [s] monotonic end of the back-off
    last_failure: float = float("-inf")  # [s] monotonic


class LoginLimiter:
    """Decides whether a login attempt may be checked now, and remembers the outcome."""

    def __init__(
        self,
        *,
        free_failures: int = 5,
        base_delay: float = 1.0,
        max_delay: float = 60.0,
        address_failures: int = 20,
        address_window: float = 600.0,
        max_tracked: int = 10_000,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.free_failures = free_failures
        self.base_delay = base_delay  # [s] the first back-off
        self.max_delay = max_delay  # [s] the longest back-off
        self.address_failures = address_failures
        self.address_window = address_window  # [s]
        self.max_tracked = max_tracked
        self._clock = clock
        self._lock = threading.Lock()
        self._accounts: OrderedDict[str, _Backoff] = OrderedDict()
        self._devices: OrderedDict[str, tuple[str, _Backoff]] = OrderedDict()  # digest -> name
        self._addresses: OrderedDict[str, deque[float]] = OrderedDict()

    # -- the three calls of a login -----------------------------------------------------
    def attempt(self, name: str, address: str, device: str | None = None) -> float:
        """Seconds to wait before ``name`` may try again from here (429), or 0: the
        attempt goes ahead and counts as a failure until :meth:`succeeded` says otherwise.

        ``device`` is the device token the client presented (its cookie), if any.
        """
        now = self._clock()
        with self._lock:
            backoff = self._device_backoff(name, device)
            trusted = backoff is not None
            if backoff is None:
                # Looked up, not made: a refused attempt must not add an entry (a flood of
                # refused names would push the real accounts' back-offs out of the table).
                backoff = self._accounts.get(name)
            wait = backoff.until - now if backoff is not None else 0.0
            failures = None
            if not trusted:
                failures = self._recent_failures(address, now)
                if len(failures) >= self.address_failures:
                    wait = max(wait, failures[0] + self.address_window - now)
            if wait > 0:
                return wait
            if backoff is None or not trusted:
                backoff = self._touch(self._accounts, name, _Backoff)
            self._count_failure(backoff, now)
            if failures is not None:
                failures.append(now)
            return 0.0

    def succeeded(self, name: str, address: str, device: str | None = None) -> str:
        """The attempt was right: take back its failure, end the back-off it was under;
        returns the client's device token for ``name`` (the one given, or a new one)."""
        with self._lock:
            backoff = self._device_backoff(name, device)
            if backoff is None:
                self._accounts.pop(name, None)
                failures = self._addresses.get(address)
                if failures:
                    failures.pop()  # the attempt's provisional failure
                device = new_token()
                self._touch(self._devices, token_digest(device), lambda: (name, _Backoff()))
            else:
                backoff.failures, backoff.until = 0, 0.0
            assert device is not None
            return device

    def is_trusted_device(self, name: str, device: str | None) -> bool:
        """Whether ``device`` is a device token issued to ``name`` at a successful login."""
        with self._lock:
            return self._device_backoff(name, device) is not None

    # -- inside -------------------------------------------------------------------------
    def _device_backoff(self, name: str, device: str | None) -> _Backoff | None:
        if not device:
            return None
        entry = self._devices.get(token_digest(device))
        if entry is None or entry[0] != name:
            return None
        self._devices.move_to_end(token_digest(device))
        return entry[1]

    def _count_failure(self, backoff: _Backoff, now: float) -> None:
        if now - backoff.last_failure > FORGET_AFTER:
            backoff.failures = 0
        backoff.failures += 1
        backoff.last_failure = now
        beyond = backoff.failures - self.free_failures
        if beyond >= 0:
            backoff.until = now + min(self.max_delay, self.base_delay * 2.0 ** min(beyond, 62))

    def _recent_failures(self, address: str, now: float) -> deque[float]:
        failures = self._touch(self._addresses, address, deque)
        while failures and now - failures[0] > self.address_window:
            failures.popleft()
        return failures

    def _touch(self, table: OrderedDict, key: str, make: Callable):
        """``table[key]`` (made if missing), now the newest; the oldest entries go beyond
        ``max_tracked``."""
        value = table.get(key)
        if value is None:
            value = table[key] = make()
            while len(table) > self.max_tracked:
                table.popitem(last=False)
        else:
            table.move_to_end(key)
        return value
