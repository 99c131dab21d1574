"""The SBW node's cycle clock: cycle starts at s_j = phase + j cycle for integer j (seconds).

Each start is computed from its integer index, never by accumulating ``cycle``, so there is
no drift over long runs.  Comparisons use a tolerance of ``TIME_TOL_S`` = 1 ns: a time within
1 ns of a start counts as *at* that start (well above the float rounding of phase + j cycle,
about 1e-16 s x j, and far below any delay or period of interest, >= 1 us).
"""

from __future__ import annotations

import math

from hilbench.errors import ConfigError

__all__ = ["TIME_TOL_S", "SbwClock"]

TIME_TOL_S = 1e-9
"""Tolerance of "at or after" comparisons of times, s."""


class SbwClock:
    """Cycle starts phase + j cycle (j any integer; the run itself starts at t = 0)."""

    def __init__(self, cycle_s: float, phase_s: float = 0.0) -> None:
        if not (math.isfinite(cycle_s) and cycle_s > 0):
            raise ConfigError(f"sbw.cycle_s: expected a cycle > 0 s, got {cycle_s}")
        if not (math.isfinite(phase_s) and phase_s >= 0):
            raise ConfigError(f"sbw.phase_s: expected a phase >= 0 s, got {phase_s}")
        self.cycle_s = float(cycle_s)
        self.phase_s = float(phase_s)

    def start(self, j: int) -> float:
        """The j-th cycle start, s."""
        return self.phase_s + j * self.cycle_s

    def index_at_or_after(self, t: float) -> int:
        """The least j with start(j) >= t - TIME_TOL_S."""
        return math.ceil((t - TIME_TOL_S - self.phase_s) / self.cycle_s)

    def next_start(self, t: float) -> float:
        """The first cycle start at or after ``t`` (a start within 1 ns of t is t's own)."""
        return self.start(self.index_at_or_after(t))

    def starts_in(self, t0: float, t1: float) -> list[float]:
        """Cycle starts s with t0 <= s < t1 (both ends with the 1 ns tolerance).

        Consecutive windows [t0, t1), [t1, t2) list every start exactly once.
        """
        j0 = self.index_at_or_after(t0)
        j1 = self.index_at_or_after(t1)
        return [self.start(j) for j in range(j0, j1)]
