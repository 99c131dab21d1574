"""Statistics over seeds: t-intervals and the paired "% vs baseline" of the paper's tables.

For a cell (distribution, peak, controller) with n seeds:

* value: mean of the metric over the seeds, with the two-sided 95 % Student-t interval
  mean +- t_{0.975, n-1} s / sqrt(n) (s the sample standard deviation);
* % vs the baseline (MPC): **paired by seed**: p_i = 100 (v_i - b_i) / b_i for the controller's
  and the baseline's run with the same seed i (same delay draws), then mean +- t-interval of
  the p_i. Pairing removes the seed-to-seed variance the two runs share;
* ``pct_of_means`` = 100 (mean v / mean b - 1), the ratio of the cell means, for reference.

A seed whose value (or baseline value) is missing or non-finite is left out of the pairs; the
number used is ``n``. With n = 1 the interval is undefined (None).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from scipy import stats as sps

__all__ = [
    "COMPARE_METRICS",
    "CompareMetric",
    "Interval",
    "aggregate",
    "metric_value",
    "paired_percent",
    "t_interval",
]


@dataclass(frozen=True)
class Interval:
    """A mean and its confidence interval [lo, hi] (None when n < 2) over n values."""

    mean: float
    lo: float | None
    hi: float | None
    n: int

    def as_dict(self) -> dict[str, float | int | None]:
        return {"mean": self.mean, "lo": self.lo, "hi": self.hi, "n": self.n}

    @property
    def half_width(self) -> float | None:
        return None if self.hi is None else self.hi - self.mean


@dataclass(frozen=True)
class CompareMetric:
    """One column of the comparison table: ``metrics[group][stat]`` of each run."""

    key: str
    group: str
    stat: str
    label: str
    unit: str


COMPARE_METRICS: tuple[CompareMetric, ...] = (
    CompareMetric("tracking_mean", "tracking_error_m", "mean", "mean tracking error", "m"),
    CompareMetric("tracking_peak", "tracking_error_m", "peak", "peak tracking error", "m"),
    CompareMetric("yaw_rate_mean", "yaw_rate_error_rad_s", "mean", "mean yaw-rate error", "rad/s"),
    CompareMetric("sideslip_mean", "sideslip_error_rad", "mean", "mean sideslip error", "rad"),
)


def t_interval(values: Sequence[float], confidence: float = 0.95) -> Interval:
    """Mean and two-sided Student-t interval of ``values`` (finite values only)."""
    xs = [v for v in values if math.isfinite(v)]
    n = len(xs)
    if n == 0:
        return Interval(math.nan, None, None, 0)
    mean = math.fsum(xs) / n
    if n < 2:
        return Interval(mean, None, None, n)
    var = math.fsum((x - mean) ** 2 for x in xs) / (n - 1)
    half = float(sps.t.ppf(0.5 + confidence / 2, n - 1)) * math.sqrt(var / n)
    return Interval(mean, mean - half, mean + half, n)


def paired_percent(
    values: Sequence[float | None], baseline: Sequence[float | None], confidence: float = 0.95
) -> Interval:
    """Mean +- t-interval of 100 (v_i - b_i) / b_i over the pairs (i-th with i-th)."""
    if len(values) != len(baseline):
        raise ValueError("paired_percent: values and baseline differ in length")
    pcts = [
        100.0 * (v - b) / b
        for v, b in zip(values, baseline, strict=True)
        if v is not None and b is not None and math.isfinite(v) and math.isfinite(b) and b != 0
    ]
    return t_interval(pcts, confidence)


def metric_value(metrics: Mapping[str, object], group: str, stat: str) -> float | None:
    """``metrics[group][stat]`` as a float, or None when missing / null / non-finite."""
    g = metrics.get(group)
    if not isinstance(g, Mapping):
        return None
    v = g.get(stat)
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        return None
    return float(v)


def _nanmean(xs: Sequence[float | None]) -> float:
    ok = [x for x in xs if x is not None]
    return math.fsum(ok) / len(ok) if ok else math.nan


def aggregate(
    runs: Sequence[Mapping[str, object]],
    *,
    baseline: str,
    cell_keys: tuple[str, ...] = ("distribution", "peak_ts"),
    metrics: tuple[CompareMetric, ...] = COMPARE_METRICS,
    confidence: float = 0.95,
) -> list[dict[str, object]]:
    """The comparison table: one row per (cell, controller), in first-seen order.

    Each run is a mapping with the ``cell_keys``, ``controller``, ``seed`` and ``metrics``.
    A row holds the cell keys, ``controller``, ``seeds`` and, per metric key, ``{"value":
    Interval, "pct": Interval | None, "pct_of_means": float | None}`` as plain dicts; ``pct``
    is None for the baseline itself or when the cell has no baseline run.
    """
    cells: dict[tuple[object, ...], dict[str, dict[object, Mapping[str, object]]]] = {}
    for run in runs:
        cell = tuple(run[k] for k in cell_keys)
        ctrl = str(run["controller"])
        m = run["metrics"]
        if not isinstance(m, Mapping):
            raise ValueError("aggregate: each run needs a metrics mapping")
        cells.setdefault(cell, {}).setdefault(ctrl, {})[run["seed"]] = m
    rows: list[dict[str, object]] = []
    for cell, by_ctrl in cells.items():
        base = by_ctrl.get(baseline)
        for ctrl, by_seed in by_ctrl.items():
            seeds = sorted(by_seed, key=str)
            row: dict[str, object] = dict(zip(cell_keys, cell, strict=True))
            row.update(controller=ctrl, seeds=len(seeds))
            for cm in metrics:
                vals = [metric_value(by_seed[s], cm.group, cm.stat) for s in seeds]
                value = t_interval([v for v in vals if v is not None], confidence)
                entry: dict[str, object] = {"value": value.as_dict(), "pct": None}
                entry["pct_of_means"] = None
                if base is not None and ctrl != baseline:
                    common = [s for s in seeds if s in base]
                    v2 = [metric_value(by_seed[s], cm.group, cm.stat) for s in common]
                    b2 = [metric_value(base[s], cm.group, cm.stat) for s in common]
                    entry["pct"] = paired_percent(v2, b2, confidence).as_dict()
                    mb = _nanmean(b2)
                    mv = _nanmean(v2)
                    entry["pct_of_means"] = (
                        100.0 * (mv / mb - 1.0) if math.isfinite(mb) and mb != 0 else None
                    )
                row[cm.key] = entry
            rows.append(row)
    return rows
