"""The networks of one (operator, tool) key: the zoom and the two viewpoint angles.

Section 3.2 of the paper gives each (operator, tool) a memory function of the place p; the
paper's only output is the zoom offset [m]. Its future work (section 6.1) adds the camera's
position on a manifold around the tool point: here two angles [rad], the azimuth and the
elevation of the viewpoint relative to the nominal view (see
:mod:`app.control.viewpoint_task`).

One scalar M-RAN per output, not one network with a vector output. A vector-output M-RAN
shares its units (centres and widths) between the outputs: the growth criteria (7)-(9) would
mix metres and radians in one error, a zoom correction would grow units for the angles
(and the reverse), and the EKF (13)-(16) would couple, through the shared covariance of the
centres and widths, outputs the operator corrects independently. Separate networks keep
the zoom network, its growth and the paper's Table 2 and Table 3 exactly as they were, and
a key whose operator never touched the viewpoint has no viewpoint network at all. The
angle networks take the zoom network's hyper-parameters (the memory's preset); Table 1's
output thresholds e_min = e_rms,min = 0.008 then read 0.008 rad (0.46°), below the 0.02 rad
one full-deflection correction asks per policy tick, as 8 mm is below the zoom's 20 mm.

Saved state (the JSON of the store's ``memories.state`` column and of exports):

- version 1, a key without viewpoint networks: the bare M-RAN state of the zoom network,
  as before this module (:mod:`app.learning.mran_state`), so that every reader of a
  zoom-only memory keeps reading it;
- version 2, a key with a viewpoint network::

      {"format": "preference-networks", "version": 2,
       "zoom": <M-RAN state>,
       "viewpoint": {"azimuth": <M-RAN state> | null, "elevation": <M-RAN state> | null}}

:meth:`PreferenceNetworks.from_state` reads both (a v1 state is a zoom-only key).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from app.learning.errors import MRANError
from app.learning.input_checks import as_finite_number, as_input
from app.learning.mran import MRAN, Units
from app.learning.state_fields import require_keys, require_mapping

DOCUMENT_FORMAT = "preference-networks"
DOCUMENT_VERSION = 2
VIEW_AXES = ("azimuth", "elevation")


class PreferenceNetworks:
    """The zoom network of a key and its viewpoint networks (None until first trained)."""

    def __init__(self, zoom: MRAN, azimuth: MRAN | None = None, elevation: MRAN | None = None) -> None:
        """Hold the networks; the viewpoint networks must take the zoom network's input."""
        for name, net in (("azimuth", azimuth), ("elevation", elevation)):
            if net is not None and net.n_inputs != zoom.n_inputs:
                raise MRANError(
                    f"the {name} network takes {net.n_inputs} inputs, the zoom network {zoom.n_inputs}"
                )
        self.zoom = zoom
        self.azimuth = azimuth
        self.elevation = elevation

    # ----------------------------------------------------------------- inspection
    @property
    def n_inputs(self) -> int:
        """Dimension of the place p (the zoom network's)."""
        return self.zoom.n_inputs

    @property
    def n_units(self) -> int:
        """Units of all the key's networks together."""
        return sum(net.n_units for net in self.all_networks())

    @property
    def max_units(self) -> int | None:
        """The unit bound of each network (the zoom network's)."""
        return self.zoom.max_units

    @max_units.setter
    def max_units(self, bound: int | None) -> None:
        for net in self.all_networks():
            net.max_units = bound

    @property
    def ekf(self) -> str:
        """The EKF mode of the networks (the zoom network's)."""
        return self.zoom.ekf

    @property
    def has_viewpoint(self) -> bool:
        """Whether a viewpoint network exists (the state is then written as version 2)."""
        return self.azimuth is not None or self.elevation is not None

    def all_networks(self) -> list[MRAN]:
        """The networks that exist, zoom first."""
        return [n for n in (self.zoom, self.azimuth, self.elevation) if n is not None]

    def is_full(self) -> bool:
        """Whether some network has reached its unit bound."""
        return any(n.max_units is not None and n.n_units >= n.max_units for n in self.all_networks())

    def units(self) -> Units:
        """The zoom network's units (what the scene draws as the memory)."""
        return self.zoom.units()

    # -------------------------------------------------------------------- predict
    def predict_one(self, x: Sequence[float] | np.ndarray) -> float:
        """The learned zoom offset at x [m]."""
        return self.zoom.predict_one(x)

    def predict_viewpoint(self, x: Sequence[float] | np.ndarray) -> tuple[float, float]:
        """The learned (azimuth, elevation) offsets at x [rad]; exactly 0 without a network."""
        if self.azimuth is None and self.elevation is None:
            as_input(x, self.n_inputs)  # the same refusal of bad input as the zoom's
            return 0.0, 0.0
        azimuth, elevation = (
            0.0 if net is None else net.predict_one(x) for net in (self.azimuth, self.elevation)
        )
        return azimuth, elevation

    # ---------------------------------------------------------------------- learn
    def learn_error(
        self,
        x: Sequence[float] | np.ndarray,
        error: float | None = None,
        *,
        azimuth: float | None = None,
        elevation: float | None = None,
    ) -> None:
        """Algorithm 1's ``Train(p, err)`` for each output given (None: not trained).

        ``error`` [m] trains the zoom, ``azimuth`` and ``elevation`` [rad] the viewpoint
        networks (created empty, with the zoom network's parameters, on first use). Every
        input is checked before anything changes; at least one error must be given.
        """
        as_input(x, self.n_inputs)
        given = {
            name: as_finite_number(value, name)
            for name, value in (("error", error), ("azimuth", azimuth), ("elevation", elevation))
            if value is not None
        }
        if not given:
            raise MRANError("nothing to learn: give the zoom error or a viewpoint error")
        if "error" in given:
            self.zoom.learn_error(x, given["error"])
        for name in VIEW_AXES:
            if name in given:
                net = getattr(self, name)
                if net is None:
                    net = self.zoom.clone()
                    net.max_units = self.zoom.max_units
                    setattr(self, name, net)
                net.learn_error(x, given[name])

    # --------------------------------------------------------------- copies, state
    def clone(self) -> PreferenceNetworks:
        """Empty networks with the same hyper-parameters (zoom only)."""
        return PreferenceNetworks(self.zoom.clone())

    def copy(self) -> PreferenceNetworks:
        """An independent copy of every network."""
        return PreferenceNetworks(
            self.zoom.copy(),
            None if self.azimuth is None else self.azimuth.copy(),
            None if self.elevation is None else self.elevation.copy(),
        )

    def to_state(self) -> dict[str, Any]:
        """The JSON-safe state: version 1 (the bare zoom state) without a viewpoint
        network, version 2 with one (module docstring)."""
        if not self.has_viewpoint:
            return self.zoom.to_state()
        return {
            "format": DOCUMENT_FORMAT,
            "version": DOCUMENT_VERSION,
            "zoom": self.zoom.to_state(),
            "viewpoint": {
                name: None if getattr(self, name) is None else getattr(self, name).to_state()
                for name in VIEW_AXES
            },
        }

    @classmethod
    def from_state(cls, state: Any) -> PreferenceNetworks:
        """The networks of a version 1 or version 2 state; refuses malformed states
        (:class:`MRANError`)."""
        state = require_mapping(state, "state")
        if state.get("format") != DOCUMENT_FORMAT:
            return cls(MRAN.from_state(dict(state)))  # version 1: the zoom network alone
        require_keys(state, ("format", "version", "zoom", "viewpoint"), "state")
        if state["version"] != DOCUMENT_VERSION:
            raise MRANError(
                f"unknown preference state version {state['version']!r}; "
                f"this library reads {DOCUMENT_VERSION}"
            )
        zoom = MRAN.from_state(dict(require_mapping(state["zoom"], "zoom state")))
        view = require_mapping(state["viewpoint"], "viewpoint state")
        require_keys(view, VIEW_AXES, "viewpoint state")
        nets = [
            None
            if view[name] is None
            else MRAN.from_state(dict(require_mapping(view[name], f"{name} state")))
            for name in VIEW_AXES
        ]
        return cls(zoom, *nets)


def as_networks(net: MRAN | PreferenceNetworks | Mapping[str, Any]) -> PreferenceNetworks:
    """``net`` as :class:`PreferenceNetworks`: a bare zoom network is wrapped, a state decoded."""
    if isinstance(net, PreferenceNetworks):
        return net
    if isinstance(net, MRAN):
        return PreferenceNetworks(net)
    return PreferenceNetworks.from_state(net)
