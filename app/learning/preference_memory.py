"""The hierarchical preference memory of the paper (section 3.2, Fig. 4, Algorithm 1).

Tool and operator are discrete indices into a table; each entry is an
independent M-RAN network over the tool position p ∈ R³ (section 3.3). The
output of a network is the *offset* from the nominal zoom distance, so an
empty network, and a key never trained, give exactly 0 and the camera behaves
as the plain active camera control (the paper's 0-state experiment, Table 2).

Algorithm 1 (:mod:`app.loop.learning_camera`) calls it so::

    zoomDist = nominal + memory.calc(operator, tool, p)        # every control tick
    # on a policy tick only (every train_every-th control tick, 10 Hz by default):
    err = j * maxChange                                          # j ∈ [-1, 1]
    if |err| > errThreshold: memory.train(operator, tool, p, err)  # section 3.3

so the memory learns at most once per policy tick, never once per control tick.

``train(p, err)`` learns toward the current output plus err, i.e. the target
y = f(p) + err, whose prior error e_n of (8) is exactly err.

Threads: the control thread calls :meth:`calc` at the control rate (100-250 Hz) and
:meth:`train` at the policy rate (10 Hz by default) while other threads (web API,
3D scene, persistence) read. One lock guards the table; it is held for one learning
step or for copying one network, never while a state is serialised. :meth:`snapshot` and
:meth:`network` return independent copies, safe to use from any thread.

Viewpoint: each key holds, besides its zoom network, the networks of the two viewpoint
angles (:class:`~app.learning.preference_networks.PreferenceNetworks`), learned the same way
(:meth:`calc_viewpoint`, :meth:`train` with ``azimuth``/``elevation``). A key whose operator
never corrected the viewpoint has none, and its offsets are exactly 0. One training of a
policy tick (zoom, azimuth and elevation together) is one revision.

Size: with ``max_units`` set (the service's ``LCP_MAX_MEMORY_UNITS``), no network of the
table (zoom or angle) grows past it, nor past :data:`GLOBAL_EKF_MAX_UNITS` with the global EKF (its
covariance grows with K²): a sample that would add a unit to a full network takes an
EKF step on the existing units instead (:class:`MRAN`'s ``max_units``), and the first
time a network is full a warning is logged. A loaded state keeps the units it has even
if more than the bound (refusing it would lose a stored memory), but never grows.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Mapping, Sequence
from typing import Any, Protocol

import numpy as np

from app.learning.errors import MRANError
from app.learning.input_checks import as_input
from app.learning.mran import MRAN
from app.learning.preference_networks import PreferenceNetworks

Key = tuple[str, str]
log = logging.getLogger(__name__)
#: Most units of a network with the global EKF: its (1+7K)² covariance is 3.9 MB at
#: K = 100 and 392 MB at K = 1000, and a step is O(K²) (its time: docs/performance.md).
GLOBAL_EKF_MAX_UNITS = 100


class _Bounded(Protocol):
    """A network, or the networks of a key, with a unit bound and an EKF mode."""

    @property
    def max_units(self) -> int | None: ...

    @property
    def ekf(self) -> str: ...


def unit_bound(net: _Bounded, max_units: int | None) -> int | None:
    """The most units ``net`` may have in a table bounded by ``max_units``: its own
    ``max_units``, the table's and, with the global EKF, :data:`GLOBAL_EKF_MAX_UNITS`,
    whichever is least (None: no bound)."""
    bounds = [b for b in (net.max_units, max_units) if b is not None]
    if net.ekf == "global":
        bounds.append(GLOBAL_EKF_MAX_UNITS)
    return min(bounds) if bounds else None


class PreferenceMemory:
    """A table (operator, tool) -> M-RAN, with Algorithm 1's ``calc`` and ``train``.

    Parameters:
        n_inputs: dimension of the position p (3: wrist position in metres).
        params: keyword arguments of :class:`MRAN` for every new network
            (default: the paper's Table 1 and MRAN's documented defaults).
        max_units: most units of any network of the table (None: the networks' own
            ``max_units``), see the module docstring.

    Example:
        >>> memory = PreferenceMemory()
        >>> memory.calc("ada", "vibrometer", [1.2, 0.3, 0.8])
        0.0
        >>> for _ in range(3):
        ...     memory.train("ada", "vibrometer", [1.2, 0.3, 0.8], -0.02)
        >>> memory.revision("ada", "vibrometer"), memory.keys()
        (3, [('ada', 'vibrometer')])
    """

    def __init__(
        self, n_inputs: int = 3, params: Mapping[str, Any] | None = None, *, max_units: int | None = None
    ) -> None:
        """Validate the network parameters once; the table starts empty."""
        if max_units is not None and (
            isinstance(max_units, bool) or not isinstance(max_units, int) or max_units < 0
        ):
            raise MRANError(f"max_units must be None or an integer >= 0, got {max_units!r}")
        self.n_inputs = n_inputs
        self.max_units = max_units
        self.params = dict(params or {})
        try:
            self._empty = MRAN(n_inputs, **self.params)  # validates; answers unknown keys
        except TypeError as exc:
            raise MRANError(f"invalid M-RAN parameters for the memory: {exc}") from None
        self._empty.max_units = self.unit_bound(self._empty)
        self.params["max_units"] = self._empty.max_units
        self._lock = threading.Lock()
        self._nets: dict[Key, PreferenceNetworks] = {}
        self._revisions: dict[Key, int] = {}
        self._full: set[Key] = set()  # keys whose network was reported full

    def unit_bound(self, net: _Bounded) -> int | None:
        """The most units ``net`` may have in this table (:func:`unit_bound`)."""
        return unit_bound(net, self.max_units)

    @staticmethod
    def _key(operator: str, tool: str) -> Key:
        for name, value in (("operator", operator), ("tool", tool)):
            if not isinstance(value, str) or not value:
                raise MRANError(f"{name} must be a non-empty string, got {value!r}")
        return operator, tool

    def calc(self, operator: str, tool: str, p: Sequence[float] | np.ndarray) -> float:
        """The learned zoom offset at position p [m]; exactly 0 for an unknown key."""
        key = self._key(operator, tool)
        with self._lock:
            nets = self._nets.get(key)
            return (self._empty if nets is None else nets.zoom).predict_one(p)

    def calc_viewpoint(
        self, operator: str, tool: str, p: Sequence[float] | np.ndarray
    ) -> tuple[float, float]:
        """The learned (azimuth, elevation) offsets [rad] at p [m]; exactly 0 without a network."""
        key = self._key(operator, tool)
        with self._lock:
            nets = self._nets.get(key)
        if nets is None:
            as_input(p, self.n_inputs)  # bad input is refused as the zoom's is
            return 0.0, 0.0
        with self._lock:
            return nets.predict_viewpoint(p)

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
        """Learn toward calc(p) + err [m] and the viewpoint offsets toward
        calc_viewpoint(p) + (azimuth, elevation) [rad], each only if not None; creates the
        key's networks on first use. One call is one revision.

        Bad input raises :class:`MRANError` and changes nothing (no network is
        created, no revision counted).
        """
        key = self._key(operator, tool)
        with self._lock:
            stored = self._nets.get(key)
            fresh = stored is None
            net = PreferenceNetworks(self._empty.clone()) if stored is None else stored
            net.learn_error(p, err, azimuth=azimuth, elevation=elevation)  # validates first
            if fresh:
                self._nets[key] = net
            self._revisions[key] = self._revisions.get(key, 0) + 1
            full = net.is_full()
        if full and key not in self._full:
            self._full.add(key)
            log.warning(
                "the memory of %s for %s is full (%d units): it no longer grows; "
                "corrections adjust its existing units",
                operator,
                tool,
                net.n_units,
            )

    def is_full(self, operator: str, tool: str) -> bool:
        """Whether the key's network has reached its unit bound (it grows no more)."""
        key = self._key(operator, tool)
        with self._lock:
            net = self._nets.get(key)
            return net is not None and net.is_full()

    def revision(self, operator: str, tool: str) -> int:
        """How many times the key's network has changed (0 for an unknown key)."""
        key = self._key(operator, tool)
        with self._lock:
            return self._revisions.get(key, 0)

    def keys(self) -> list[Key]:
        """The (operator, tool) keys that have a network, in creation order."""
        with self._lock:
            return list(self._nets)

    def network(self, operator: str, tool: str) -> MRAN:
        """An independent copy of the key's zoom network (an empty one for an unknown key)."""
        key = self._key(operator, tool)
        with self._lock:
            nets = self._nets.get(key)
            return (self._empty if nets is None else nets.zoom).copy()

    def networks(self, operator: str, tool: str) -> PreferenceNetworks:
        """An independent copy of all the key's networks (empty ones for an unknown key)."""
        key = self._key(operator, tool)
        with self._lock:
            nets = self._nets.get(key)
            return PreferenceNetworks(self._empty.copy()) if nets is None else nets.copy()

    def snapshot(self, operator: str, tool: str) -> dict[str, Any]:
        """``{"operator", "tool", "revision", "state"}``: the key's state at a revision
        (version 1 without viewpoint networks, version 2 with them).

        Safe from any thread: the lock is held only to copy the network; the
        state is serialised outside it.
        """
        key = self._key(operator, tool)
        with self._lock:
            nets = self._nets.get(key)
            net = PreferenceNetworks(self._empty.copy()) if nets is None else nets.copy()
            revision = self._revisions.get(key, 0)
        return {"operator": operator, "tool": tool, "revision": revision, "state": net.to_state()}

    def load(
        self, operator: str, tool: str, state: Mapping[str, Any], *, revision: int | None = None
    ) -> None:
        """Replace the key's networks by a saved state, version 1 or 2 (validated first).

        The revision becomes ``revision`` (a stored memory's, at start-up) or, when None,
        grows by one; it never goes back.
        """
        key = self._key(operator, tool)
        net = PreferenceNetworks.from_state(state)
        if net.n_inputs != self.n_inputs:
            raise MRANError(f"state has n_inputs={net.n_inputs}, this memory takes {self.n_inputs}")
        net.max_units = self.unit_bound(net)
        with self._lock:
            current = self._revisions.get(key, 0)
            self._nets[key] = net
            self._full.discard(key)
            self._revisions[key] = current + 1 if revision is None else max(current, revision)

    def forget(self, operator: str, tool: str) -> int:
        """Drop the key's networks (the offsets are 0 again); returns the new revision."""
        key = self._key(operator, tool)
        with self._lock:
            self._nets.pop(key, None)
            self._full.discard(key)
            self._revisions[key] = self._revisions.get(key, 0) + 1
            return self._revisions[key]

    def n_units(self, operator: str, tool: str) -> int:
        """Units of the key's networks together (0 for an unknown key), without copying them."""
        key = self._key(operator, tool)
        with self._lock:
            net = self._nets.get(key)
            return net.n_units if net is not None else 0
