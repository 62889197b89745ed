"""The state stream of ``/ws``: built and encoded once per period, the same text to everyone.

One task of the app (started in the lifespan) takes the control core's newest state every
``1 / LCP_STATE_RATE_HZ`` seconds, builds the ``state`` message once and encodes it twice:
for the controlling connection (``"controller": true``) and for observers. It hands the
text to each connection's writer (:meth:`Connection.offer_state`), which sends the newest
one it holds: a client that reads slowly skips states, it never makes a backlog. Observers
get every k-th state, ``LCP_OBSERVER_STATE_RATE_HZ`` (an observer watches; only the
operator in control needs the full rate). Before, every connection built and encoded its
own state at the full rate: with 200 observers that alone saturated the event loop, and the
e-stop request queued behind it (docs/performance.md, "Many observers").
"""

from __future__ import annotations

import asyncio
import logging
import time

from app.api.connections import ConnectionHub
from app.api.state_view import state_message
from app.service import Service

log = logging.getLogger(__name__)
FAILURE_LOG_INTERVAL_S = 10.0  # [s] a state that cannot be built is logged at most this often


class StateFanout:
    """The one producer of ``state`` messages for every websocket of a hub."""

    def __init__(self, service: Service, hub: ConnectionHub) -> None:
        settings = service.settings
        self.service = service
        self.hub = hub
        self.period = 1.0 / settings.state_rate_hz  # [s]
        #: an observer gets every ``observer_every``-th state
        self.observer_every = max(1, round(settings.state_rate_hz / settings.observer_state_rate_hz))
        self.frames = 0  # states built so far
        self._logged_failure_at = float("-inf")  # [s] monotonic

    def publish(self) -> None:
        """Build the newest state once and offer it to every connection that is due one."""
        connections = self.hub.connections
        if not connections:
            return
        core_state = self.service.control.state()
        if core_state is None:
            return
        self.frames += 1
        observers_due = self.frames % self.observer_every == 0
        if not observers_due and self.hub.controller is None:
            return
        message = state_message(
            self.service,
            core_state,
            controller=False,
            controller_name=self.hub.controller_name,
            observers=self.hub.observers,
        )
        observer_text = message.model_dump_json() if observers_due else None
        controller_text = None
        for connection in connections:
            if connection.controller:
                if controller_text is None:
                    controller_text = message.model_copy(update={"controller": True}).model_dump_json()
                connection.offer_state(controller_text)
            elif observer_text is not None:
                connection.offer_state(observer_text)

    async def run(self) -> None:
        """Publish every period until cancelled; a late period is skipped, not made up."""
        next_frame = time.monotonic()
        while True:
            next_frame += self.period
            await asyncio.sleep(max(0.0, next_frame - time.monotonic()))
            try:
                self.publish()
            except Exception:  # never let one bad snapshot end the stream for everyone
                if time.monotonic() - self._logged_failure_at > FAILURE_LOG_INTERVAL_S:
                    self._logged_failure_at = time.monotonic()
                    log.exception("could not build the state message")
            if next_frame < time.monotonic() - self.period:
                next_frame = time.monotonic()
