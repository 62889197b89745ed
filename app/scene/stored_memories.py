"""The memories the scene draws, read where they live: in the database.

The scene never asks the control core for a network. It draws committed revisions: the
live key's committed revision comes with every state of the core, the other keys' are
looked up every :data:`REFRESH_S`, and a network is read (and decoded) only when the
revision the scene wants to draw has changed. A stored state of either version (1: the bare
zoom network, 2: with the viewpoint networks) is decoded as
:class:`~app.learning.preference_networks.PreferenceNetworks`: the zoom field draws its zoom
network, the viewpoint field its two angle networks.
"""

from __future__ import annotations

import logging
import time
from typing import Any

from app.learning import MRAN, MRANError
from app.learning.preference_networks import PreferenceNetworks
from app.store.repository import Repository

log = logging.getLogger(__name__)
REFRESH_S = 1.0  # [s] between two looks at the stored keys and their revisions
Key = tuple[str, str]


class StoredMemories:
    """Committed memories' keys, revisions and networks, from the repository."""

    def __init__(self, repository: Repository, params: dict[str, Any], n_inputs: int = 3) -> None:
        self.repository = repository
        self._empty = MRAN(n_inputs, **params)  # what a key without a network shows
        self._revisions: dict[Key, int] = {}
        self._with_network: list[Key] = []
        self._looked_at = -float("inf")

    def refresh(self, now: float | None = None) -> bool:
        """Look at the stored keys again if :data:`REFRESH_S` has passed; True if it did."""
        now = time.monotonic() if now is None else now
        if now - self._looked_at < REFRESH_S:
            return False
        self._looked_at = now
        try:
            rows = self.repository.memory_revisions()  # no network is read or decoded
        except Exception as error:  # the database is away: draw what was read last
            log.warning("could not read the stored memories: %s", error)
            return False
        self._revisions = {(operator, tool): revision for operator, tool, revision, _ in rows}
        self._with_network = [(operator, tool) for operator, tool, _, units in rows if units > 0]
        return True

    def keys(self) -> list[Key]:
        """The keys that have a stored network (as of the last refresh)."""
        return list(self._with_network)

    def revision(self, key: Key) -> int:
        """The key's committed revision as of the last refresh (0: never stored)."""
        return self._revisions.get(key, 0)

    def network(self, key: Key) -> MRAN:
        """The key's stored zoom network (an empty one if it has none or it cannot be read)."""
        return self.networks(key).zoom

    def networks(self, key: Key) -> PreferenceNetworks:
        """The key's stored networks, a version 1 or 2 state (an empty zoom network alone if
        it has none or it cannot be read)."""
        empty = PreferenceNetworks(self._empty.copy())
        try:
            record = self.repository.memory(*key)
        except Exception as error:
            log.warning("could not read the memory of %s for %s: %s", *key, error)
            return empty
        if record is None or not record.state:
            return empty
        try:
            return PreferenceNetworks.from_state(record.state)
        except MRANError as error:
            log.error("the stored memory of %s for %s is unusable: %s", *key, error)
            return empty
