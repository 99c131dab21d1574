"""Running statistics of an error signal: count, mean |e|, peak |e|, RMS and signed mean."""

from __future__ import annotations

import math

from hilbench.errors import ConfigError
from hilbench.metrics.sketch import CompensatedSum

__all__ = ["RunningStats"]


class RunningStats:
    """Constant-memory statistics of a stream e_1 .. e_n.

    * ``mean`` = (1/n) sum |e_k|  (mean absolute value: what "mean error" means here)
    * ``signed_mean`` = (1/n) sum e_k
    * ``peak`` = max |e_k|
    * ``rms`` = sqrt((1/n) sum e_k^2)

    Sums are compensated, so a million samples lose no accuracy.  Every statistic is None
    while ``count`` is 0.
    """

    __slots__ = ("_abs", "_count", "_peak", "_signed", "_sq")

    def __init__(self) -> None:
        self._count = 0
        self._abs = CompensatedSum()
        self._signed = CompensatedSum()
        self._sq = CompensatedSum()
        self._peak = 0.0

    def add(self, x: float) -> None:
        """Add one finite sample."""
        if not math.isfinite(x):
            raise ConfigError(f"RunningStats.add expects a finite number, got {x}")
        self._count += 1
        a = abs(x)
        # CompensatedSum.add of |x|, x and x^2, written out (the same operations in the same
        # order: the same bits; a run adds ~10 samples a period, and the calls were a third
        # of this method's time)
        acc = self._abs
        s, t = acc._sum, acc._sum + a
        acc._comp += (s - t) + a if abs(s) >= a else (a - t) + s
        acc._sum = t
        acc = self._signed
        s, t = acc._sum, acc._sum + x
        acc._comp += (s - t) + x if abs(s) >= a else (x - t) + s
        acc._sum = t
        q = x * x
        acc = self._sq
        s, t = acc._sum, acc._sum + q
        acc._comp += (s - t) + q if abs(s) >= q else (q - t) + s
        acc._sum = t
        self._peak = max(self._peak, a)

    def merge(self, other: RunningStats) -> None:
        """Combine with the statistics of another stream."""
        self._count += other._count
        self._abs.add(other._abs.value)
        self._signed.add(other._signed.value)
        self._sq.add(other._sq.value)
        self._peak = max(self._peak, other._peak)

    @property
    def count(self) -> int:
        return self._count

    @property
    def mean(self) -> float | None:
        """Mean absolute value."""
        return self._abs.value / self._count if self._count else None

    @property
    def signed_mean(self) -> float | None:
        return self._signed.value / self._count if self._count else None

    @property
    def peak(self) -> float | None:
        """Largest absolute value."""
        return self._peak if self._count else None

    @property
    def rms(self) -> float | None:
        return math.sqrt(self._sq.value / self._count) if self._count else None

    def summary(self) -> dict[str, float | None]:
        """``{"mean", "peak", "rms", "signed_mean"}`` (None when empty)."""
        return {
            "mean": self.mean,
            "peak": self.peak,
            "rms": self.rms,
            "signed_mean": self.signed_mean,
        }
