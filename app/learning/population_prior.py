"""A population memory per tool: what the other operators taught, as one key's networks.

A new operator, or an operator with a tool new to them, would start from an empty memory
(the plain active camera control of section 2.3) and pay in corrections for what every
other operator has already taught. The population prior is the starting point instead:
one :class:`~app.learning.preference_networks.PreferenceNetworks` per tool, fitted to
the others' *learned fields* (not to the union of their raw corrections: a correction
``err`` is relative to the network of the operator who gave it at that moment, so
corrections from different operators, or from one operator at different times, are not
samples of one function; the learned field is what those corrections converged to).

The fit, per output (zoom, azimuth, elevation):

1. **Sites**: where the operators taught (their corrections' places; without them, their
   units' centres), thinned to a cover in which no two sites are closer than the
   network's novelty distance ε (the distance under which M-RAN (7) grows no unit), and
   at most ``max_units`` of them (farthest-point order).
2. **Targets**: at each site, the mean of the operators' fields weighted by each
   operator's *support* there, exp(−d²/σ₁²) with d the distance to the nearest place
   where they taught and σ₁ the first unit's width: an operator who never worked near a
   site has no say there, instead of pulling it toward 0 (or, for a memory that itself
   started from the population, toward the population it started from).
3. **Units**: one Gaussian unit per site, with M-RAN's own width rule (κ × the distance
   to the nearest other site, at most the first unit's width), and the weights that make
   the network pass through the targets (a ridge least-squares solve). The network is an
   ordinary M-RAN (:meth:`~app.learning.mran.MRAN.from_units`): the operator's own
   corrections train it by Algorithm 1 unchanged.

Bounded: the sites (and so the units) never exceed ``max_units``, the solve is one
(K, K) system per output. Pure and deterministic: the service runs it in the background,
never in the control loop.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from app.learning.errors import MRANError
from app.learning.mran import MRAN
from app.learning.preference_networks import VIEW_AXES, PreferenceNetworks

#: Most sites (and units per output) of a population network without a table bound.
DEFAULT_MAX_SITES = 200
#: Ridge of the weights' solve, relative to the diagonal (1: a unit's own response).
RIDGE = 1e-6
#: Least summed support at a site for the others' fields to set its target there.
MIN_SUPPORT = 0.05


@dataclass(frozen=True)
class OperatorField:
    """One operator's memory for a tool, and the places [m] (M, 3) where they taught it."""

    networks: PreferenceNetworks
    sites: np.ndarray


@dataclass(frozen=True)
class PopulationPrior:
    """The population's networks for one tool, and what they were made from."""

    networks: PreferenceNetworks
    operators: int  # the fields that contributed (an empty one does not)
    sites: int  # units of the zoom network


def build_population_prior(
    fields: Sequence[OperatorField],
    params: Mapping[str, Any] | None = None,
    *,
    max_units: int | None = None,
) -> PopulationPrior:
    """The population networks fitted to ``fields`` (see the module docstring).

    ``params`` are the M-RAN hyper-parameters of the memory the prior will start (its
    preset); ``max_units`` bounds the units of each output (None:
    :data:`DEFAULT_MAX_SITES`). No field, or only empty ones, gives empty networks.

    Raises:
        MRANError: invalid parameters, or a field whose sites are not finite (M, N).
    """
    params = dict(params or {})
    params.pop("max_units", None)
    template = MRAN(_n_inputs(fields), **params)
    bound = DEFAULT_MAX_SITES if max_units is None else max_units
    used = [f for f in fields if f.networks.n_units > 0]
    zoom = _fit([f.networks.zoom for f in used], used, template, bound)
    views: dict[str, MRAN | None] = {}
    for axis in VIEW_AXES:
        nets = [getattr(f.networks, axis) for f in used]
        with_view = [(net, f) for net, f in zip(nets, used, strict=True) if net is not None and net.n_units]
        views[axis] = (
            _fit([n for n, _ in with_view], [f for _, f in with_view], template, bound) if with_view else None
        )
    networks = PreferenceNetworks(zoom, views["azimuth"], views["elevation"])
    return PopulationPrior(networks, len(used), zoom.n_units)


def _n_inputs(fields: Sequence[OperatorField]) -> int:
    sizes = {f.networks.n_inputs for f in fields}
    if len(sizes) > 1:
        raise MRANError(f"the operators' memories take different inputs: {sorted(sizes)}")
    return sizes.pop() if sizes else 3


def _fit(nets: Sequence[MRAN], fields: Sequence[OperatorField], template: MRAN, bound: int) -> MRAN:
    """One output's population network: units at the thinned sites through the targets."""
    if not nets or bound == 0:
        return template.clone()
    taught = [_sites(f, net) for f, net in zip(fields, nets, strict=True)]
    sites = _thinned(np.vstack(taught), template, bound)
    outputs = np.stack([net.predict_many(sites) for net in nets])  # (operators, K)
    support = np.stack([_support(places, sites, _first_width(template)) for places in taught])
    total = support.sum(axis=0)
    targets = np.where(total >= MIN_SUPPORT, (support * outputs).sum(axis=0) / np.maximum(total, 1e-12), 0.0)
    widths = _widths(sites, template)
    phi = np.exp(-(((sites[:, None, :] - sites[None, :, :]) / widths[None, :, :]) ** 2).sum(axis=2))
    weights = np.linalg.solve(phi + RIDGE * np.eye(len(sites)), targets)
    params = {k: v for k, v in template.params().items() if k != "n_inputs"}
    return MRAN.from_units(sites, widths, weights, **params)


def _sites(field: OperatorField, net: MRAN) -> np.ndarray:
    sites = np.asarray(field.sites, dtype=float)
    if sites.size == 0:
        return net.units().centres
    if sites.ndim != 2 or sites.shape[1] != net.n_inputs or not np.isfinite(sites).all():
        raise MRANError(
            f"an operator's sites must be finite ({len(sites)}, {net.n_inputs}), got {sites.shape}"
        )
    return sites


def _thinned(sites: np.ndarray, template: MRAN, bound: int) -> np.ndarray:
    """Sites at least ε apart (the first of each neighbourhood kept), at most ``bound``
    of them, the farthest from those already kept first."""
    spacing = float(template.epsilon)
    kept: list[np.ndarray] = []
    for site in sites:
        if not kept or np.min(np.linalg.norm(np.asarray(kept) - site, axis=1)) >= spacing:
            kept.append(site)
    cover = np.asarray(kept)
    if len(cover) <= bound:
        return cover
    chosen = [0]
    distance = np.linalg.norm(cover - cover[0], axis=1)
    while len(chosen) < bound:
        far = int(distance.argmax())
        chosen.append(far)
        distance = np.minimum(distance, np.linalg.norm(cover - cover[far], axis=1))
    return cover[sorted(chosen)]


def _support(places: np.ndarray, sites: np.ndarray, width: float) -> np.ndarray:
    """exp(−d²/width²) at each site, d the distance to the nearest of ``places``, in [0, 1]."""
    d2 = ((sites[:, None, :] - places[None, :, :]) ** 2).sum(axis=2).min(axis=1)
    return np.exp(-d2 / width**2)


def _first_width(template: MRAN) -> float:
    """The width [m] of a network's first unit: ``first_width``, or κ·ε."""
    return template.kappa * template.epsilon if template.first_width is None else template.first_width


def _widths(sites: np.ndarray, template: MRAN) -> np.ndarray:
    """M-RAN's width rule per site: κ × the nearest other site's distance, at most the
    first unit's width (κ·ε or ``first_width``), the same on every axis."""
    first = _first_width(template)
    if len(sites) == 1:
        return np.full(sites.shape, first)
    gaps = np.linalg.norm(sites[:, None, :] - sites[None, :, :], axis=2)
    np.fill_diagonal(gaps, np.inf)
    width = np.minimum(template.kappa * gaps.min(axis=1), first)
    return np.repeat(np.maximum(width, template.min_width)[:, None], sites.shape[1], axis=1)
