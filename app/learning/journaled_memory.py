"""A preference memory that keeps its uncommitted corrections, so that a key can be moved
onto a newer stored network without losing them.

Cells that share one database each train their own copy of an operator's memory. When a
newer revision arrives from the database (another cell committed, the operator took
control, an import), the live network is replaced by that revision *plus* this cell's
corrections that the newer one does not hold yet: each :meth:`train` is journaled with the
revision it produced, until the memory sync reports it committed (:meth:`drop_journal`), and
:meth:`install` replays the journal after a given revision onto the new network.

The replay uses ``learn_error(p, err)``, Algorithm 1's ``Train``: a correction is "this
much closer (or farther) than the memory gave here", so it applies to the newer network
as it did to the older one; a viewpoint correction ("this much farther round") likewise.
The expensive part of a move (decoding the stored state,
replaying what the memory sync knows) happens in the caller's thread; :meth:`install` only
replays the few corrections trained since and swaps the network in under the lock, so the
control thread never waits for a decode.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from app.learning.mran import MRAN
from app.learning.preference_memory import Key, PreferenceMemory
from app.learning.preference_networks import PreferenceNetworks, as_networks


class JournalEntry(NamedTuple):
    """One training of a key: the revision it made, the position [m], the zoom error [m]
    and the viewpoint errors [rad] (None: that output was not trained)."""

    revision: int
    position: tuple[float, ...]  # [m], one value per input of the network
    error: float | None
    azimuth: float | None = None
    elevation: float | None = None

    def replay(self, net: PreferenceNetworks) -> None:
        """Train ``net`` as this entry trained the live networks."""
        net.learn_error(self.position, self.error, azimuth=self.azimuth, elevation=self.elevation)


def _number(value: float | None) -> float | None:
    return None if value is None else float(value)


class JournaledMemory(PreferenceMemory):
    """A :class:`PreferenceMemory` whose trainings are journaled until committed."""

    def __init__(
        self, n_inputs: int = 3, params: dict | None = None, *, max_units: int | None = None
    ) -> None:
        """As :class:`PreferenceMemory`; the journal starts empty."""
        super().__init__(n_inputs, params, max_units=max_units)
        self._journal_lock = threading.RLock()  # train, install: one at a time per memory
        self._journal: dict[Key, list[JournalEntry]] = {}

    def train(
        self,
        operator: str,
        tool: str,
        p: Sequence[float] | np.ndarray,
        err: float | None,
        *,
        azimuth: float | None = None,
        elevation: float | None = None,
    ) -> None:
        """As :meth:`PreferenceMemory.train`, and journal it with the revision it made."""
        key = self._key(operator, tool)
        with self._journal_lock:
            super().train(operator, tool, p, err, azimuth=azimuth, elevation=elevation)
            revision = self.revision(operator, tool)
            position = tuple(float(v) for v in np.asarray(p, dtype=float).reshape(-1))
            self._journal.setdefault(key, []).append(
                JournalEntry(revision, position, _number(err), _number(azimuth), _number(elevation))
            )

    def journal_after(self, operator: str, tool: str, revision: int) -> list[JournalEntry]:
        """The key's journaled trainings that made a revision after ``revision``, oldest first."""
        key = self._key(operator, tool)
        with self._journal_lock:
            return [e for e in self._journal.get(key, ()) if e.revision > revision]

    def drop_journal(self, operator: str, tool: str, revision: int) -> None:
        """Forget the key's journal up to ``revision`` (committed: the store holds it)."""
        key = self._key(operator, tool)
        with self._journal_lock:
            kept = [e for e in self._journal.get(key, ()) if e.revision > revision]
            if kept:
                self._journal[key] = kept
            else:
                self._journal.pop(key, None)

    def new_network(self) -> PreferenceNetworks:
        """Empty networks with this memory's parameters (what a first training starts from)."""
        return PreferenceNetworks(self._empty.clone())

    def install(
        self, operator: str, tool: str, net: PreferenceNetworks | MRAN | None, replayed_through: int
    ) -> int:
        """Make ``net`` the key's networks (a bare zoom network: no viewpoint); returns the
        key's new revision.

        ``net`` holds this memory's journal up to ``replayed_through`` (a revision of the
        key); the entries after it, trained since ``net`` was made, are replayed onto it
        first. ``None`` is no network (a forgotten or never stored memory). The revision
        grows by one, as for any change.
        """
        key = self._key(operator, tool)
        net = None if net is None else as_networks(net)
        if net is not None and net.n_inputs != self.n_inputs:
            raise ValueError(f"the network takes {net.n_inputs} inputs, this memory {self.n_inputs}")
        with self._journal_lock:
            later = [e for e in self._journal.get(key, ()) if e.revision > replayed_through]
            if later and net is None:
                net = self.new_network()
            if net is not None:  # a stored network never grows past this table's bound
                net.max_units = self.unit_bound(net)
            for entry in later:
                assert net is not None  # made above whenever there is something to replay
                entry.replay(net)
            with self._lock:
                if net is None:
                    self._nets.pop(key, None)
                else:
                    self._nets[key] = net
                self._full.discard(key)  # a fuller network is told of again
                self._revisions[key] = self._revisions.get(key, 0) + 1
                return self._revisions[key]
