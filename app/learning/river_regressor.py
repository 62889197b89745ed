"""The M-RAN network as a river regressor, for the online-learning community.

:class:`MRANRegressor` is :class:`~app.learning.mran.MRAN` (the paper's section 3.3)
behind river's ``Regressor`` interface: ``learn_one(x, y)`` and ``predict_one(x)`` on
dict features, ``clone``, parameters by constructor name. It passes river's own
``river.checks.check_estimator`` (a test of this repository runs it), so that it can be
compared with river's regressors on river's streams.

Features: the network's inputs are the feature names of the first sample learnt, in
sorted order (dict order never matters). A feature missing from a later sample reads as
0; a feature never seen at the first sample is ignored, as M-RAN's input dimension is
fixed. Before the first sample the network predicts its bias (0 by default).

This module is the only one that imports river (an optional extra: ``pip install
'learning-camera[research]'``); the service never imports it.
"""

from __future__ import annotations

import math
import typing

from river import base

from app.learning.mran import MRAN


class MRANRegressor(base.Regressor):
    """M-RAN (Yingwei, Sundararajan and Saratchandran, 1997) with the paper's modifications,
    as a river regressor.

    Parameters are :class:`~app.learning.mran.MRAN`'s (Table 1 of the paper by default),
    with ``max_units`` bounded by default so that memory stays bounded on any stream.

    Example:
        >>> model = MRANRegressor()
        >>> model.predict_one({"x": 0.0})
        0.0
        >>> model.learn_one({"x": 0.0}, 1.0)
        >>> model.predict_one({"x": 0.0})
        1.0
    """

    def __init__(
        self,
        epsilon: float = 0.4,
        e_min: float = 0.008,
        e_rms_min: float = 0.008,
        q: float = 0.4,
        kappa: float = 0.1,
        ekf: str = "local",
        window: int = 10,
        first_width: float | None = None,
        r: float = 1.0,
        p0: float = 1.0,
        width_scaled: bool = True,
        learn_bias: bool = False,
        bias: float = 0.0,
        max_units: int | None = 200,
    ) -> None:
        self.epsilon = epsilon
        self.e_min = e_min
        self.e_rms_min = e_rms_min
        self.q = q
        self.kappa = kappa
        self.ekf = ekf
        self.window = window
        self.first_width = first_width
        self.r = r
        self.p0 = p0
        self.width_scaled = width_scaled
        self.learn_bias = learn_bias
        self.bias = bias
        self.max_units = max_units
        self._features: tuple[typing.Hashable, ...] | None = None
        self._net: MRAN | None = None

    @property
    def n_units(self) -> int:
        """The network's hidden units (0 before the first sample)."""
        return 0 if self._net is None else self._net.n_units

    def _network(self, features: tuple[typing.Hashable, ...]) -> MRAN:
        return MRAN(len(features), **self._get_params())  # the constructor's own names

    def _vector(self, x: dict) -> list[float]:
        assert self._features is not None
        values = []
        for name in self._features:
            value = float(x.get(name, 0.0) or 0.0)
            values.append(value if math.isfinite(value) else 0.0)
        return values

    def learn_one(self, x: dict, y: base.typing.RegTarget) -> None:
        """Learn the target ``y`` at ``x`` (one M-RAN step: grow a unit or an EKF step)."""
        if self._net is None:
            if not x:
                return  # nothing to learn from: the inputs are fixed at the first sample
            self._features = tuple(sorted(x, key=str))
            self._net = self._network(self._features)
        self._net.learn_one(self._vector(x), float(y))

    def predict_one(self, x: dict) -> float:
        """The network's output at ``x`` (its bias before the first sample)."""
        if self._net is None:
            return float(self.bias)
        return self._net.predict_one(self._vector(x))

    @classmethod
    def _unit_test_params(cls) -> typing.Iterator[dict[str, typing.Any]]:
        """The paper's parameters, and the product preset's wider units with the global EKF."""
        yield {}
        yield {"epsilon": 0.1, "kappa": 0.4, "first_width": 0.2, "ekf": "global", "max_units": 50}
