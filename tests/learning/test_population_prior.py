"""The population prior: a fit to the operators' learned fields where they taught."""

from __future__ import annotations

import numpy as np
import pytest

from app.learning import MRAN, MRANError
from app.learning.population_prior import OperatorField, build_population_prior
from app.learning.preference_networks import PreferenceNetworks
from app.learning.presets import preset_parameters

PRODUCT = preset_parameters("product")
PLACES = np.array([[1.9, 0.0, 1.0], [1.9, 0.5, 0.8], [2.3, -0.4, 1.2]])  # [m] > 0.4 m apart


def _taught(offsets: list[float], places: np.ndarray = PLACES) -> OperatorField:
    """An operator who taught ``offsets`` [m] at ``places`` (one unit each, as M-RAN grows them)."""
    net = MRAN(3, **PRODUCT)
    for place, offset in zip(places, offsets, strict=True):
        for _ in range(30):
            net.learn_one(place, offset)
    return OperatorField(PreferenceNetworks(net), places)


def test_no_operator_gives_an_empty_memory():
    prior = build_population_prior([], PRODUCT)
    assert prior.operators == 0 and prior.networks.n_units == 0
    assert prior.networks.predict_one(PLACES[0]) == 0.0


def test_the_prior_is_the_mean_of_the_fields_where_both_taught():
    a, b = _taught([0.20, -0.10, 0.05]), _taught([0.30, -0.20, 0.15])
    prior = build_population_prior([a, b], PRODUCT)
    assert prior.operators == 2 and prior.sites == 3
    for place, want in zip(PLACES, [0.25, -0.15, 0.10], strict=True):
        assert prior.networks.predict_one(place) == pytest.approx(want, abs=0.01)
    assert abs(prior.networks.predict_one([1.0, -1.5, 0.3])) < 1e-3, "far from every taught place: nominal"
    assert prior.networks.zoom.params() == MRAN(3, **PRODUCT).params(), "the memory's own M-RAN"


def test_an_operator_has_no_say_where_they_never_taught():
    a = _taught([0.20, -0.10, 0.05])
    # b's network answers everywhere (a copy of an old population, say) but b taught only the first place
    b_net = _taught([0.40, 0.40, 0.40]).networks
    b = OperatorField(b_net, PLACES[:1])
    prior = build_population_prior([a, b], PRODUCT)
    assert prior.networks.predict_one(PLACES[0]) == pytest.approx(0.30, abs=0.01)  # both
    assert prior.networks.predict_one(PLACES[1]) == pytest.approx(-0.10, abs=0.01)  # a alone
    assert prior.networks.predict_one(PLACES[2]) == pytest.approx(0.05, abs=0.01)


def test_the_units_stay_within_the_bound_and_epsilon_apart():
    rng = np.random.default_rng(3)
    places = rng.uniform([1.5, -1.0, 0.5], [2.5, 1.0, 1.5], size=(300, 3))
    fields = [_taught(list(rng.normal(0, 0.1, 300)), places)]
    prior = build_population_prior(fields, PRODUCT, max_units=40)
    centres = prior.networks.zoom.units().centres
    assert len(centres) == 40
    gaps = np.linalg.norm(centres[:, None] - centres[None], axis=2) + np.eye(40)
    assert gaps.min() >= PRODUCT["epsilon"]


def test_the_viewpoint_networks_warm_start_too():
    a = _taught([0.2, 0.1, 0.0])
    for place in PLACES:
        for _ in range(30):
            a.networks.learn_error(place, None, azimuth=0.3 - a.networks.predict_viewpoint(place)[0])
    prior = build_population_prior([a, _taught([0.1, 0.1, 0.1])], PRODUCT)
    assert prior.networks.has_viewpoint
    assert prior.networks.predict_viewpoint(PLACES[1])[0] == pytest.approx(0.3, abs=0.01)
    assert prior.networks.elevation is None, "nobody taught the elevation"
    restored = PreferenceNetworks.from_state(prior.networks.to_state())
    assert restored.predict_viewpoint(PLACES[1]) == prior.networks.predict_viewpoint(PLACES[1])


def test_bad_sites_are_refused():
    field = _taught([0.1, 0.1, 0.1])
    with pytest.raises(MRANError, match="finite"):
        build_population_prior([OperatorField(field.networks, np.array([[np.nan, 0.0, 1.0]]))], PRODUCT)
    with pytest.raises(MRANError, match="finite"):
        build_population_prior([OperatorField(field.networks, np.zeros((2, 2)))], PRODUCT)
