"""The robots' links as the state shows them, read off the loop's thread.

A real robot's driver may answer its link figures from another process (a pipe round
trip), which the control tick must not wait for; this thread reads both drivers a few
times a second and keeps the latest figures for the loop's snapshots.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable, Mapping

from app.control.robot_driver import RobotDriver

log = logging.getLogger(__name__)
#: The figures of a link that the state carries (the drivers report more).
STATE_KEYS = (
    "driver",
    "connected",
    "cycle_ms",
    "ipoc",
    "robot_delay",
    "late_answers",
    "max_consecutive_late",
    "answer_p99_ms",
    "packets",
    "sessions",
    "dropped_malformed",
    "dropped_foreign",
    "fault",
)


def link_summary(status: Mapping[str, object]) -> dict[str, object]:
    """The state's figures of one link, from a driver's ``link_status()``."""
    return {key: status[key] for key in STATE_KEYS if key in status}


class LinkMonitor:
    """Reads each robot's link figures every ``interval`` [s] in a thread of its own and
    hands each reading, whole, to ``publish`` (the loop's ``links``)."""

    def __init__(
        self,
        drivers: Mapping[str, RobotDriver],
        publish: Callable[[dict[str, dict[str, object]]], None],
        interval: float = 0.2,
    ) -> None:
        self.drivers = dict(drivers)
        self.publish = publish
        self.interval = interval  # [s]
        self.links: dict[str, dict[str, object]] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="link-monitor", daemon=True)
        self.read()

    def read(self) -> dict[str, dict[str, object]]:
        """Read every driver now; the figures replace :attr:`links` whole (one reference)."""
        links = {}
        for name, driver in self.drivers.items():
            try:
                links[name] = link_summary(driver.link_status())
            except (OSError, EOFError, ValueError) as error:  # a driver's process is gone
                links[name] = {"driver": "unknown", "connected": False, "fault": str(error)}
        self.links = links
        self.publish(links)
        return links

    def start(self) -> None:
        """Start reading."""
        self._thread.start()

    def stop(self) -> None:
        """Stop reading."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)

    def _run(self) -> None:
        while not self._stop.wait(self.interval):
            try:
                self.read()
            except Exception:  # the figures are for show: never stop the cell for them
                log.exception("reading the robot links failed")
