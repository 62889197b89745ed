"""Standard test problems for sequential function approximators (M-RAN literature).

- Hermite polynomial f(x) = 1.1 (1 − x + 2x²) exp(−x²/2) on [−4, 4]: 2000
  uniformly random training inputs (seeded), tested on 201 evenly spaced points.
- Mackey–Glass series dx/dt = 0.2 x(t−17) / (1 + x(t−17)¹⁰) − 0.1 x(t), with
  x = 1.2 for t ≤ 0, integrated by RK4 with step 0.1 (the delayed value at a
  half step is the mean of its two neighbours on the grid) and sampled at
  integer t. Inputs [x(t), x(t−6), x(t−12), x(t−18)], target x(t+85); the first
  1000 time units are discarded as transient; 4000 consecutive training
  samples, then the next 500 for testing. Error as NDEI = RMSE / std(target).

References: Yingwei, Sundararajan and Saratchandran, Neural Computation 9(2),
1997; Platt, Neural Computation 3(2), 1991 (Mackey–Glass with t+85).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Problem(NamedTuple):
    """A training stream and a test set."""

    name: str
    X_train: np.ndarray  #: (n, N)
    y_train: np.ndarray  #: (n,)
    X_test: np.ndarray  #: (m, N)
    y_test: np.ndarray  #: (m,)


def hermite(x: np.ndarray) -> np.ndarray:
    """1.1 (1 − x + 2x²) exp(−x²/2)."""
    return 1.1 * (1.0 - x + 2.0 * x**2) * np.exp(-(x**2) / 2.0)


def hermite_problem(seed: int = 0, n_train: int = 2000, n_test: int = 201) -> Problem:
    """Random training inputs on [−4, 4], evenly spaced test inputs."""
    x = np.random.default_rng(seed).uniform(-4.0, 4.0, n_train)
    x_test = np.linspace(-4.0, 4.0, n_test)
    return Problem("hermite", x[:, None], hermite(x), x_test[:, None], hermite(x_test))


def mackey_glass_series(n_time: int, dt: float = 0.1, tau: float = 17.0, x0: float = 1.2) -> np.ndarray:
    """x(t) at t = 0, 1, …, n_time − 1 (RK4, constant history x0 for t ≤ 0)."""
    lag, per = round(tau / dt), round(1.0 / dt)
    x = [x0] * (lag + 1)

    def rate(now: float, delayed: float) -> float:
        """dx/dt from x(t) and x(t − τ)."""
        return 0.2 * delayed / (1.0 + delayed**10) - 0.1 * now

    for i in range(lag, lag + n_time * per):
        d0, d1 = x[i - lag], x[i - lag + 1]
        half = 0.5 * (d0 + d1)
        now = x[i]
        k1 = rate(now, d0)
        k2 = rate(now + 0.5 * dt * k1, half)
        k3 = rate(now + 0.5 * dt * k2, half)
        k4 = rate(now + dt * k3, d1)
        x.append(now + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4))
    return np.array(x[lag::per][:n_time])


def mackey_glass_problem(
    n_train: int = 4000, n_test: int = 500, transient: int = 1000, horizon: int = 85
) -> Problem:
    """Predict x(t + 85) from x(t), x(t − 6), x(t − 12), x(t − 18)."""
    series = mackey_glass_series(transient + n_train + n_test + horizon + 1)
    t = np.arange(transient, transient + n_train + n_test)
    X = np.stack([series[t], series[t - 6], series[t - 12], series[t - 18]], axis=1)
    y = series[t + horizon]
    return Problem("mackey-glass", X[:n_train], y[:n_train], X[n_train:], y[n_train:])
