"""A bounded, cheap latency histogram in whole bit times (the medium's background frames)."""

from __future__ import annotations

import math

__all__ = ["LatencyHistogram"]


class LatencyHistogram:
    """Latencies counted in whole nominal bit times (exact to one bit time; bounded: above
    ``cap`` bits one bin per 64 bits).  Cheap enough for every background frame."""

    __slots__ = ("bins", "cap", "count", "max_s", "t_bit")

    def __init__(self, t_bit: float, cap: int = 1 << 16) -> None:
        self.t_bit = t_bit
        self.cap = cap
        self.bins: dict[int, int] = {}
        self.count = 0
        self.max_s = 0.0

    def add(self, latency_s: float) -> None:
        k = int(latency_s / self.t_bit)
        if k > self.cap:
            k = self.cap + ((k - self.cap) >> 6 << 6)
        self.bins[k] = self.bins.get(k, 0) + 1
        self.count += 1
        if latency_s > self.max_s:
            self.max_s = latency_s

    def quantile(self, q: float) -> float | None:
        """The order statistic of rank floor(q (n - 1)), as its bin's upper edge (s)."""
        if not self.count:
            return None
        rank, seen = math.floor(q * (self.count - 1)), 0
        for k in sorted(self.bins):
            seen += self.bins[k]
            if seen > rank:
                return min((k + 1) * self.t_bit, self.max_s)
        return self.max_s
