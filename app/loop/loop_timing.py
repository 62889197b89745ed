"""The control loop's timing figures, as :meth:`ControlLoop.timing` reports them."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class LoopTimingFigures:
    """How long the latest ticks took (up to 10 000) and how many came late."""

    ticks: int
    late_ticks: int
    late_ratio: float  # late ticks / ticks
    worst_lateness_ms: float  # [ms] the latest a tick began after its deadline
    compute_p50_ms: float  # [ms] a tick's compute time, wall clock
    compute_p99_ms: float
    compute_max_ms: float
    compute_cpu_p50_ms: float  # [ms] the loop thread's own CPU time per tick: compute minus
    compute_cpu_p99_ms: float  # the time it waited (GIL, preemption)
    rate_hz: float  # [Hz] the loop's rate
