"""One million learning steps per EKF mode from a random stream stay finite and PSD."""

from __future__ import annotations

import numpy as np
import pytest

from app.learning import MRAN

STEPS = 1_000_000
#: Growth is bounded so that the global filter's O(D²) step stays cheap; the
#: local filter gets more units. Everything else is Table 1 and the defaults.
MAX_UNITS = {"local": 20, "global": 4}


def run_stream(mode: str, steps: int, seed: int) -> dict:
    """Learn ``steps`` samples x ~ U[0, 1]³ m, y ~ U[-1, 1] m; return the final arrays."""
    net = MRAN(3, ekf=mode, max_units=MAX_UNITS[mode])
    rng = np.random.default_rng(seed)
    chunk = 100_000
    for _ in range(steps // chunk):
        X = rng.uniform(0.0, 1.0, (chunk, 3))
        Y = rng.uniform(-1.0, 1.0, chunk)
        for x, y in zip(X.tolist(), Y.tolist(), strict=True):
            net.learn_one(x, y)
    units = net.units()
    return {
        "n_units": net.n_units,
        "n_seen": net.to_state()["state"]["n_seen"],
        "centres": units.centres,
        "widths": units.widths,
        "weights": units.weights,
        "prediction": net.predict_one([0.5, 0.5, 0.5]),
        "covariance": net.covariance(),
    }


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["local", "global"])
def test_a_million_random_steps_leave_parameters_finite_and_covariance_psd(mode):
    result = run_stream(mode, STEPS, seed=1)
    assert result["n_seen"] == STEPS
    assert 1 <= result["n_units"] <= MAX_UNITS[mode]
    for name in ("centres", "widths", "weights", "covariance"):
        assert np.isfinite(result[name]).all(), name
    assert np.isfinite(result["prediction"])
    assert np.all(result["widths"] > 0.0)
    P = result["covariance"]
    blocks = P[None] if mode == "global" else P
    assert np.array_equal(blocks, np.swapaxes(blocks, 1, 2))
    eigenvalues = np.linalg.eigvalsh(blocks)
    assert eigenvalues.min() >= -1e-9 * eigenvalues.max()
