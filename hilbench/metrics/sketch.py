"""Bounded-memory, deterministic quantile estimation (a DDSketch-style log histogram).

A value x > 0 goes to bucket k = ceil(log_gamma(x)), gamma = (1 + a) / (1 - a), which holds
(gamma^(k-1), gamma^k]; the bucket's representative 2 gamma^k / (gamma + 1) is within a
relative error a of every value in it (Masson, Rim, Lee, "DDSketch", VLDB 2019).  Negative
values use a mirror store on |x|; |x| < ``min_positive`` counts as zero.

Accuracy: :meth:`QuantileSketch.quantile` returns the q-quantile as the order statistic of
rank floor(q (n - 1)) (numpy's ``method="lower"``), to within relative error ``a`` (default
0.1 %), clamped to the exact [min, max]; q = 0 and q = 1 are exact.  Count, sum, mean, min
and max are exact (the sum is compensated).  Memory is at most ``max_bins`` buckets per sign:
with a = 0.1 % and 8192 buckets that spans 7 decades; beyond it the smallest-magnitude
buckets are collapsed together, so only the quantiles nearest zero lose accuracy.

Everything is deterministic: the same values in the same order give the same state.
"""

from __future__ import annotations

import math

from hilbench.errors import ConfigError

__all__ = ["CompensatedSum", "QuantileSketch"]


class CompensatedSum:
    """Neumaier-compensated running sum (error independent of the number of terms)."""

    __slots__ = ("_comp", "_sum")

    def __init__(self) -> None:
        self._sum = 0.0
        self._comp = 0.0

    def add(self, x: float) -> None:
        t = self._sum + x
        if abs(self._sum) >= abs(x):
            self._comp += (self._sum - t) + x
        else:
            self._comp += (x - t) + self._sum
        self._sum = t

    @property
    def value(self) -> float:
        return self._sum + self._comp


class _Store:
    """Bucket counts of one sign; keys below ``floor`` are folded into it (collapsing)."""

    __slots__ = ("counts", "floor", "max_bins")

    def __init__(self, max_bins: int) -> None:
        self.counts: dict[int, int] = {}
        self.floor: int | None = None
        self.max_bins = max_bins

    def add(self, key: int, n: int = 1) -> None:
        if self.floor is not None and key < self.floor:
            key = self.floor
        self.counts[key] = self.counts.get(key, 0) + n
        if len(self.counts) > self.max_bins:
            self._collapse()

    def _collapse(self) -> None:
        keys = sorted(self.counts)
        cut = len(keys) - self.max_bins
        new_floor = keys[cut]
        folded = sum(self.counts.pop(k) for k in keys[:cut])
        self.counts[new_floor] += folded
        self.floor = new_floor


class QuantileSketch:
    """Streaming quantiles with relative accuracy ``relative_accuracy`` (see module docs).

    >>> s = QuantileSketch()
    >>> for v in (0.01, 0.02, 0.03):
    ...     s.add(v)
    >>> round(s.quantile(0.5), 4)
    0.02
    """

    def __init__(
        self,
        relative_accuracy: float = 1e-3,
        *,
        max_bins: int = 8192,
        min_positive: float = 1e-12,
    ) -> None:
        if not 0.0 < relative_accuracy < 1.0:
            raise ConfigError(f"relative_accuracy must be in (0, 1), got {relative_accuracy}")
        if max_bins < 2:
            raise ConfigError(f"max_bins must be >= 2, got {max_bins}")
        if not (math.isfinite(min_positive) and min_positive > 0):
            raise ConfigError(f"min_positive must be a positive number, got {min_positive}")
        self.relative_accuracy = relative_accuracy
        self.max_bins = max_bins
        self.min_positive = min_positive
        self._gamma = (1.0 + relative_accuracy) / (1.0 - relative_accuracy)
        self._log_gamma = math.log(self._gamma)
        self._pos = _Store(max_bins)
        self._neg = _Store(max_bins)
        self._zero = 0
        self._count = 0
        self._sum = CompensatedSum()
        self._min = math.inf
        self._max = -math.inf

    # ------------------------------------------------------------------ input
    def _key(self, magnitude: float) -> int:
        return math.ceil(math.log(magnitude) / self._log_gamma)

    def _value(self, key: int) -> float:
        return 2.0 * math.exp(key * self._log_gamma) / (self._gamma + 1.0)

    def add(self, x: float) -> None:
        """Add one finite value."""
        if not math.isfinite(x):
            raise ConfigError(f"QuantileSketch.add expects a finite number, got {x}")
        x = float(x)
        if x > self.min_positive:
            self._pos.add(self._key(x))
        elif x < -self.min_positive:
            self._neg.add(self._key(-x))
        else:
            self._zero += 1
        self._count += 1
        self._sum.add(x)
        self._min = min(self._min, x)
        self._max = max(self._max, x)

    def merge(self, other: QuantileSketch) -> None:
        """Add every value of ``other`` (same accuracy and zero threshold required)."""
        if (other.relative_accuracy, other.min_positive) != (
            self.relative_accuracy,
            self.min_positive,
        ):
            raise ConfigError("cannot merge QuantileSketch objects of different accuracy")
        for mine, theirs in ((self._pos, other._pos), (self._neg, other._neg)):
            if theirs.floor is not None and (mine.floor is None or theirs.floor > mine.floor):
                for key in [k for k in mine.counts if k < theirs.floor]:
                    mine.add(theirs.floor, mine.counts.pop(key))
                mine.floor = theirs.floor
            for key in sorted(theirs.counts):
                mine.add(key, theirs.counts[key])
        self._zero += other._zero
        self._count += other._count
        self._sum.add(other._sum.value)
        self._min = min(self._min, other._min)
        self._max = max(self._max, other._max)

    # ------------------------------------------------------------------ output
    @property
    def count(self) -> int:
        return self._count

    @property
    def bins(self) -> int:
        """Buckets in use (the memory footprint, at most 2 max_bins + 1)."""
        return len(self._pos.counts) + len(self._neg.counts) + (1 if self._zero else 0)

    @property
    def sum(self) -> float:
        return self._sum.value

    @property
    def mean(self) -> float | None:
        return self._sum.value / self._count if self._count else None

    @property
    def min(self) -> float | None:
        return self._min if self._count else None

    @property
    def max(self) -> float | None:
        return self._max if self._count else None

    def quantile(self, q: float) -> float | None:
        """The q-quantile (0 <= q <= 1) to within the relative accuracy; None when empty."""
        if not 0.0 <= q <= 1.0:
            raise ConfigError(f"quantile q must be in [0, 1], got {q}")
        if self._count == 0:
            return None
        if q == 0.0:
            return self._min
        if q == 1.0:
            return self._max
        rank = q * (self._count - 1)
        cum = 0
        value = self._max
        for key in sorted(self._neg.counts, reverse=True):
            cum += self._neg.counts[key]
            if cum > rank:
                value = -self._value(key)
                break
        else:
            cum += self._zero
            if cum > rank:
                value = 0.0
            else:
                for key in sorted(self._pos.counts):
                    cum += self._pos.counts[key]
                    if cum > rank:
                        value = self._value(key)
                        break
        return min(max(value, self._min), self._max)
