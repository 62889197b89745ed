"""Summaries of timing samples for the benchmarks: medians and tail percentiles."""

from __future__ import annotations

import numpy as np


def percentiles_ms(samples_ns: list[int] | np.ndarray) -> dict[str, float]:
    """p50, p99 and max of nanosecond samples, in milliseconds."""
    values = np.asarray(samples_ns, dtype=float) / 1e6
    return {
        "p50": float(np.percentile(values, 50)),
        "p99": float(np.percentile(values, 99)),
        "max": float(values.max()),
    }
