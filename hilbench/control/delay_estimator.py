"""Online delay knowledge of the VCU, built only from what the SBW reports back.

Two quantities come from the SBW status frames (``hilbench.delay.types``):

* network delay of each command: arrival time minus send time (``ArrivalReport``);
* age of the command the SBW applied in each cycle, in controller periods:
  ``round((latched_s - sent_s) / Ts)`` (``LatchReport``).  The histogram of ages over a sliding
  window says which past command is active in an interval: the weights of UM-AMPC's uncertain
  input model.  Its upper quantile is the delay upper bound tau-bar of Eq. 11.
"""

from __future__ import annotations

import bisect
import math
from collections import deque
from collections.abc import Iterable

import numpy as np
import numpy.typing as npt

from hilbench.delay.types import DelayFeedback
from hilbench.scenario.model import DelayEstimatorConfig

__all__ = ["DelayEstimator"]


class DelayEstimator:
    """Sliding-window delay statistics from SBW feedback (no ground truth)."""

    def __init__(self, ts: float, cfg: DelayEstimatorConfig) -> None:
        self.ts = ts
        self.cfg = cfg
        self._ages: deque[int] = deque(maxlen=cfg.window)
        self._counts = np.zeros(cfg.ceiling_steps + 1, dtype=np.int64)
        self._net: deque[float] = deque(maxlen=cfg.window)
        # the window's delays kept sorted as they come and go (the quantile of every step
        # without a sort); NaNs are counted instead, as they do not sort
        self._net_sorted: list[float] = []
        self._net_nans = 0
        self.last_network_delay_s: float | None = None
        self.recovered: dict[int, float] = {}
        """Network delay recovered per command seq (arrival - send), s; bounded to the window."""

    def reset(self) -> None:
        self._ages.clear()
        self._counts[:] = 0
        self._net.clear()
        self._net_sorted.clear()
        self._net_nans = 0
        self.last_network_delay_s = None
        self.recovered.clear()

    def update(self, feedback: DelayFeedback) -> None:
        """Ingest the reports that arrived since the previous controller step."""
        arrivals = feedback.arrivals
        if arrivals:
            net, recovered, keep = self._net, self.recovered, 4 * self.cfg.window
            srt, full, d = self._net_sorted, net.maxlen, 0.0
            for a in arrivals:
                d = a.arrived_s - a.sent_s
                if len(net) == full:
                    old = net[0]
                    if math.isnan(old):
                        self._net_nans -= 1
                    else:
                        del srt[bisect.bisect_left(srt, old)]
                net.append(d)
                if math.isnan(d):
                    self._net_nans += 1
                else:
                    bisect.insort(srt, d)
                recovered[a.seq] = d
                if len(recovered) > keep:
                    del recovered[next(iter(recovered))]
            self.last_network_delay_s = d
        if feedback.latches:
            ages, counts = self._ages, self._counts
            ceiling = self.cfg.ceiling_steps
            for lr in feedback.latches:
                if lr.sent_s is None:
                    continue
                age = math.floor((lr.latched_s - lr.sent_s) / self.ts + 0.5)
                age = min(max(age, 0), ceiling)
                if len(ages) == ages.maxlen:
                    counts[ages[0]] -= 1
                ages.append(age)
                counts[age] += 1

    @property
    def observed(self) -> int:
        """Number of latch reports in the window."""
        return len(self._ages)

    def bound_steps(self) -> int:
        """Delay upper bound tau-bar in periods: the window's age quantile, clipped."""
        lo, hi = self.cfg.floor_steps, self.cfg.ceiling_steps
        if not self._ages:
            return lo
        # the first age whose cumulative count reaches the quantile (searchsorted, left)
        target = self.cfg.quantile * len(self._ages) - 1e-9
        q, acc = 0, 0
        for q, count in enumerate(self._counts.tolist()):  # noqa: B007 (q is the result)
            acc += count
            if acc >= target:
                break
        else:
            q += 1
        return min(max(q, lo), hi)

    def age_weights(self, bound: int) -> npt.NDArray[np.float64]:
        """Probability that the active command has age 0..bound (ages above fold into bound)."""
        w = np.zeros(bound + 1)
        if not self._ages:
            w[min(self.cfg.floor_steps, bound)] = 1.0
            return w
        c = self._counts.astype(np.float64)
        w[:] = c[: bound + 1] if bound + 1 <= c.size else np.pad(c, (0, bound + 1 - c.size))
        w[bound] += c[bound + 1 :].sum()
        return np.asarray(w / w.sum(), dtype=np.float64)

    def median_age(self) -> int:
        """Median age of the active command (the delay predictor's fixed delay), periods."""
        if not self._ages:
            return self.cfg.floor_steps
        cum = np.cumsum(self._counts)
        return int(np.searchsorted(cum, 0.5 * cum[-1] - 1e-9))

    def network_delay_bound_s(self) -> float:
        """Upper quantile of the recovered network delays in the window, s (Eq. 8's tau)."""
        if not self._net:
            return self.cfg.floor_steps * self.ts
        if self._net_nans:
            return math.nan  # as numpy: a NaN in the window
        return _quantile_sorted(self._net_sorted, self.cfg.quantile)


def _quantile_linear(values: Iterable[float], q: float) -> float:
    """``numpy.quantile(values, q)`` (method "linear"), bit for bit, without numpy's overhead.
    NaN in the window gives NaN."""
    v = list(values)
    if any(math.isnan(x) for x in v):
        return math.nan
    return _quantile_sorted(sorted(v), q)


def _quantile_sorted(v: list[float], q: float) -> float:
    """The linear quantile of the sorted, NaN-free values v_0..v_{n-1}: h = (n - 1) q,
    i = floor(h), g = h - i, and v_i + (v_{i+1} - v_i) g, evaluated as
    v_{i+1} - (v_{i+1} - v_i)(1 - g) when g >= 0.5 (numpy's ``_lerp``, exact at both ends)."""
    n = len(v)
    h = (n - 1) * q
    if h >= n - 1:
        return float(v[-1])
    i = math.floor(h)
    g = h - i
    a, b = v[i], v[i + 1]
    diff = b - a
    return float(b - diff * (1 - g)) if g >= 0.5 else float(a + diff * g)
