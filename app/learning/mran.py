"""The modified M-RAN network of the paper (section 3.3, equations (3)-(16)).

Output (3) with Gaussian units of diagonal width (5), see
:mod:`app.learning.gaussian_layer`: f(x) = α0 + Σ_k α_k φ_k(x). For a sample
(x_n, y_n) with prior error e_n = y_n − f(x_n) and μ_nr the centre nearest to
x_n (Euclidean), a unit is added only when all three hold:

    ‖x_n − μ_nr‖ > ε_n                                   (7)
    |e_n| > e_min                                        (8)
    e_rms,n = sqrt(Σ_{i=n−M+1..n} e_i² / M) > e_rms,min  (9)

The paper prints (8) without the absolute value; a memory must also learn
negative corrections (the operator pulls the camera closer), so |e_n| is used,
as in the original M-RAN. In (9) errors not seen yet (n < M) count as zero.
The new unit gets (10)-(12): α = e_n, μ = x_n and, in every dimension, the
width κ·‖x_n − μ_nr‖. The paper writes κ(x_n − μ_nr), whose components can be
zero or negative; a width must be positive, so the norm is used in every
dimension (the paper's case: "all dimensions were of equal magnitude"). The
first unit has no nearest unit; its width is ``first_width``. The threshold is
ε_n = max(ε·γⁿ, ε_min) as in the original M-RAN; γ = 1 (default) keeps it
fixed at ε as the paper does (Table 1).

Otherwise the parameters take one EKF step, (13)-(16), over all parameters
(``ekf="global"``, :mod:`app.learning.ekf_global`) or over the units near the
sample (``ekf="local"``, :mod:`app.learning.ekf_local`). With ``prune=True`` a
unit whose normalised output |α_k φ_k| / max_j |α_j φ_j| at the sample (before
the step; all units count as idle when every output is 0) stays below δ for
``prune_window`` consecutive samples is removed (the original M-RAN; the paper
turns it off, and so do we by default).

Scaled shape variances (``width_scaled=True``, the default): the paper's P0·I
and Q·I treat a centre or a width in metres like a weight. With Table 1's
Q = 0.4 m² and widths of a few centimetres that is badly scaled: under a little
position noise a unit's width collapses and the taught place is lost a few millimetres
away (docs/performance.md, "Scaled shape variances"). We multiply the initial variance
and Q of unit
k's centre and width parameters in dimension j by σ_kj², which is the paper's
EKF on the rescaled parameters (α, μ/σ, σ/σ) and identical to it when the
widths are 1. ``width_scaled=False`` gives the literal P0·I and Q·I.

References: Yingwei, Sundararajan and Saratchandran, Neural Computation 9(2),
1997 (M-RAN); Kadirkamanathan and Niranjan, Neural Computation 5(6), 1993
(RANEKF); Li, Sundararajan and Saratchandran, IEE Proc. CTA 147(4), 2000 (EMRAN).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from typing import Any

import numpy as np

from app.learning.ekf_global import GlobalEKF
from app.learning.ekf_local import LocalEKF
from app.learning.errors import MRANError
from app.learning.gaussian_layer import GaussianLayer, Units
from app.learning.input_checks import as_batch, as_finite_number, as_input
from app.learning.mran_params import PARAM_NAMES, check_params
from app.learning.mran_state import check_units, decode_state, encode_state

__all__ = ["MRAN", "Units"]


class MRAN:
    """Minimal resource-allocating network with EKF learning (paper section 3.3).

    Parameters (the first five default to Table 1):
        n_inputs: dimension N of x (3 for a wrist position).
        epsilon: ε of (7), novelty distance [input units]; ε_max when decaying.
        e_min: e_min of (8) [output units].
        e_rms_min: e_rms,min of (9) [output units].
        q: Q of (16), random-walk variance added at each step.
        kappa: κ of (12), new width = κ · distance to the nearest unit.
        ekf: "local" (default) or "global". "global" keeps one covariance over
            all 1 + 7K parameters ((1 + 7K)² numbers, 392 MB at K = 1000) and a
            step is O(K²); "local" keeps a unit's own 7 × 7 block (49 numbers),
            a step costs the nearest-unit search plus a constant, and teaching
            one place never raises the uncertainty of the units elsewhere. Both
            pass the paper's memory experiment; their accuracy against the k-NN
            and their speed (``learning-camera bench mran``) are in
            docs/performance.md.
        window: M of (9), in training samples. The memory trains at most once
            per policy tick (Algorithm 1, :mod:`app.loop.learning_camera`: every
            ``train_every``-th control tick, 10 Hz by default), so 10 samples
            are at least 10 policy ticks (1 s at the default rates), and a
            single correction cannot grow a unit by itself unless
            |e| > √M · e_rms,min.
        first_width: width of the first unit (no nearest unit); None means κ·ε,
            the narrowest width the growth rule gives any later unit.
        r: R of (15), measurement-noise variance; 1 as in the original M-RAN
            (only Q/R and p0/R matter to the gain).
        p0: initial variance of a new unit's parameters; 1 as in M-RAN.
        epsilon_min, epsilon_decay: ε_n = max(ε·γⁿ, ε_min), γ = epsilon_decay;
            γ = 1 (default) keeps ε fixed as the paper does.
        width_scaled: scale the shape variances by σ² (module docstring).
        learn_bias: whether the EKF adapts α0. False by default: a learnt bias
            takes part of every correction and shifts the output everywhere;
            fixed, an empty network returns exactly ``bias`` and teaching one
            place leaves far places untouched.
        bias: α0 (its initial value when learnt); 0, the nominal zoom.
        prune: enable the original M-RAN pruning (off, as in the paper).
        prune_threshold: δ, normalised output below which a unit is idle.
        prune_window: consecutive idle samples before a unit is removed.
        max_units: bound on K (None: none); at the bound, samples that would
            grow a unit take an EKF step instead.
        min_width: floor on every width after an EKF step, keeping φ finite (at least
            ``MIN_WIDTH_FLOOR`` = 1e-12); a loaded state holds no narrower width.
        n_active: "local" only, most units per step: the winner (nearest unit)
            plus the largest responses. 1 is EMRAN.
        active_response: "local" only, least φ_k(x) of a non-winner to update.

    Example:
        >>> net = MRAN(1)
        >>> net.predict_one([0.0])
        0.0
        >>> net.learn_one([0.0], 1.0)  # |e| = 1, e_rms = 1/sqrt(10): grows
        >>> net.n_units, net.predict_one([0.0])
        (1, 1.0)
    """

    # The hyper-parameters, stored verbatim under their constructor names (river's way).
    n_inputs: int
    epsilon: float
    e_min: float
    e_rms_min: float
    q: float
    kappa: float
    ekf: str
    window: int
    first_width: float | None
    r: float
    p0: float
    epsilon_min: float
    epsilon_decay: float
    width_scaled: bool
    learn_bias: bool
    bias: float
    prune: bool
    prune_threshold: float
    prune_window: int
    max_units: int | None
    min_width: float
    n_active: int
    active_response: float

    def __init__(
        self,
        n_inputs: int,
        *,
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
        epsilon_min: float = 0.0,
        epsilon_decay: float = 1.0,
        width_scaled: bool = True,
        learn_bias: bool = False,
        bias: float = 0.0,
        prune: bool = False,
        prune_threshold: float = 0.01,
        prune_window: int = 100,
        max_units: int | None = None,
        min_width: float = 1e-6,
        n_active: int = 1,
        active_response: float = 0.01,
    ) -> None:
        """Validate and store the hyper-parameters verbatim; start with no unit."""
        params = {name: value for name, value in locals().items() if name in PARAM_NAMES}
        check_params(params)
        self.__dict__.update(params)
        self._layer = GaussianLayer(n_inputs)
        self._bias = float(bias)
        self._n_seen = 0
        self._sq_errors: deque[float] = deque(maxlen=window)
        self._idle = np.zeros(0, dtype=np.int64)
        filter_class = GlobalEKF if ekf == "global" else LocalEKF
        self._ekf = filter_class(
            2 * n_inputs + 1,
            r=r,
            q=q,
            p0=p0,
            learn_bias=learn_bias,
            width_scaled=width_scaled,
            min_width=min_width,
            n_active=n_active,
            active_response=active_response,
        )

    # ---------------------------------------------------------------- inspection
    @property
    def n_units(self) -> int:
        """Number K of hidden units."""
        return self._layer.alpha.shape[0]

    def params(self) -> dict[str, Any]:
        """The hyper-parameters, under their constructor names."""
        return {name: getattr(self, name) for name in PARAM_NAMES}

    def units(self) -> Units:
        """Copies of the centres, widths and weights of the units (for drawing)."""
        return self._layer.units()

    def covariance(self) -> np.ndarray:
        """A copy of the EKF covariance: (D, D) if global, (K, 2N+1, 2N+1) blocks if local."""
        return self._ekf.covariance()

    def __repr__(self) -> str:
        """The class with the parameters that differ from the defaults, and K."""
        defaults = MRAN(self.n_inputs).params()
        changed = "".join(f", {k}={v!r}" for k, v in self.params().items() if v != defaults[k])
        return f"MRAN({self.n_inputs}{changed})  # {self.n_units} units"

    # ----------------------------------------------------------------- predict
    def predict_one(self, x: Sequence[float] | np.ndarray) -> float:
        """f(x) of (3); exactly ``bias`` (0) while the network has no unit."""
        return self._bias + self._layer.output(as_input(x, self.n_inputs))

    def predict_many(self, X: Sequence[Sequence[float]] | np.ndarray) -> np.ndarray:
        """f at each row of X, shape (n, N) -> (n,); for drawing fields."""
        return self._bias + self._layer.output_many(as_batch(X, self.n_inputs))

    # ------------------------------------------------------------------- learn
    def learn_one(self, x: Sequence[float] | np.ndarray, y: float) -> None:
        """Learn one sample (x, y): grow a unit if (7)-(9) hold, else one EKF step."""
        self._learn(as_input(x, self.n_inputs), as_finite_number(y, "y"), error=None)

    def learn_error(self, x: Sequence[float] | np.ndarray, error: float) -> None:
        """Learn toward predict_one(x) + error (Algorithm 1's ``Train(p, err)``)."""
        self._learn(as_input(x, self.n_inputs), None, as_finite_number(error, "error"))

    def _learn(self, x: np.ndarray, target: float | None, error: float | None) -> None:
        layer, k = self._layer, self.n_units
        if k:
            dist2, d, phi = layer.responses(x)
            nearest = int(dist2.argmin())
            distance = math.sqrt(dist2[nearest])
            f = self._bias + float(layer.alpha @ phi)
        else:
            d, phi, nearest, distance, f = None, None, -1, math.inf, self._bias
        if error is None:
            assert target is not None  # learn_one gives a target, learn_error an error
            e = target - f
        else:
            e = error
        self._sq_errors.append(e * e)
        e_rms = math.sqrt(sum(self._sq_errors) / self.window)
        epsilon_n = self.epsilon
        if self.epsilon_decay != 1.0:
            epsilon_n = max(epsilon_n * self.epsilon_decay**self._n_seen, self.epsilon_min)
        self._n_seen += 1
        idle = self._idle_units(phi) if self.prune and k and phi is not None else None
        room = self.max_units is None or k < self.max_units
        if room and distance > epsilon_n and abs(e) > self.e_min and e_rms > self.e_rms_min:
            width = self.kappa * distance if k else self._first_width()
            self._add_units(x[None], np.full((1, self.n_inputs), width), np.array([e]))
        elif k or self.learn_bias:
            self._bias += self._ekf.adjust(layer, e, d, phi, nearest)
        if idle is not None:
            self._prune(idle)

    def _first_width(self) -> float:
        return self.kappa * self.epsilon if self.first_width is None else self.first_width

    def _add_units(self, centres: np.ndarray, widths: np.ndarray, weights: np.ndarray) -> None:
        self._layer.extend(centres, np.maximum(widths, self.min_width), weights)
        self._idle = np.concatenate([self._idle, np.zeros(weights.shape[0], np.int64)])
        self._ekf.add_units(self._layer, weights.shape[0])

    def _idle_units(self, phi: np.ndarray) -> np.ndarray:
        out = np.abs(self._layer.alpha * phi)
        top = out.max()
        return out < self.prune_threshold * top if top > 0 else np.ones(out.shape[0], bool)

    def _prune(self, idle: np.ndarray) -> None:
        k = idle.shape[0]
        self._idle[:k] = np.where(idle, self._idle[:k] + 1, 0)
        keep = self._idle < self.prune_window
        if not keep.all():
            self._layer.keep(keep)
            self._idle = self._idle[keep]
            self._ekf.remove_units(keep)

    # ------------------------------------------------------------ copies, state
    def clone(self) -> MRAN:
        """A fresh, empty network with the same hyper-parameters."""
        return MRAN(**self.params())

    def copy(self) -> MRAN:
        """An independent copy with the same hyper-parameters and learned state."""
        twin = object.__new__(MRAN)
        twin.__dict__.update(self.__dict__)
        twin._layer, twin._ekf = self._layer.copy(), self._ekf.copy()
        twin._idle = self._idle.copy()
        twin._sq_errors = deque(self._sq_errors, maxlen=self.window)
        return twin

    @classmethod
    def from_units(cls, centres: np.ndarray, widths: np.ndarray, weights: np.ndarray, **params: Any) -> MRAN:
        """A network holding these units, each with its initial covariance, as if just grown.

        ``centres`` and ``widths`` are (K, N), ``weights`` (K,); N comes from
        ``centres``; ``params`` are the other constructor arguments.
        """
        if np.ndim(centres) != 2:
            raise MRANError(f"centres must be (K, N), got shape {np.shape(centres)}")
        n = np.shape(centres)[1]
        net = cls(n, **params)
        centres, widths, weights = check_units(centres, widths, weights, n)
        net._add_units(centres, widths, weights)
        return net

    def to_state(self) -> dict[str, Any]:
        """A JSON-safe dict: format version, hyper-parameters and learned state."""
        layer = self._layer
        learned = {
            "n_seen": self._n_seen,
            "bias": self._bias,
            "weights": layer.alpha.tolist(),
            "centres": layer.mu.T.tolist(),
            "widths": layer.sigma.T.tolist(),
            "idle": self._idle.tolist(),
            "squared_errors": list(self._sq_errors),
            "covariance": self._ekf.to_state(),
        }
        return encode_state(self.params(), learned)

    @classmethod
    def from_state(cls, state: dict[str, Any]) -> MRAN:
        """The network saved by :meth:`to_state`; refuses malformed states."""
        params, learned = decode_state(state)
        net = cls(**params)
        net._ekf.load_state(learned["covariance"], learned["weights"].shape[0])
        net._layer.extend(learned["centres"], learned["widths"], learned["weights"])
        net._idle = learned["idle"]
        net._bias = learned["bias"]
        net._n_seen = learned["n_seen"]
        net._sq_errors.extend(learned["squared_errors"])
        return net
