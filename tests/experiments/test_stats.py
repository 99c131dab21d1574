"""t-intervals, the paired % vs baseline and the aggregated comparison table."""

from __future__ import annotations

import math

import pytest

from hilbench.experiments.stats import aggregate, paired_percent, t_interval


def test_t_interval_matches_textbook_value() -> None:
    # n = 5, mean 3, s = sqrt(2.5), t_{0.975,4} = 2.776445
    iv = t_interval([1.0, 2.0, 3.0, 4.0, 5.0])
    assert iv.mean == pytest.approx(3.0)
    assert iv.n == 5
    half = 2.7764451051977987 * math.sqrt(2.5 / 5)
    assert iv.lo == pytest.approx(3.0 - half, rel=1e-9)
    assert iv.hi == pytest.approx(3.0 + half, rel=1e-9)


def test_t_interval_single_value_and_nonfinite() -> None:
    iv = t_interval([2.0, math.nan])
    assert iv.mean == 2.0 and iv.lo is None and iv.hi is None and iv.n == 1
    assert t_interval([]).n == 0


def test_paired_percent_pairs_by_position() -> None:
    # per pair: -50 %, -50 %, +0 % -> mean -33.3 %
    iv = paired_percent([1.0, 2.0, 4.0], [2.0, 4.0, 4.0])
    assert iv.mean == pytest.approx(-100.0 / 3.0)
    assert iv.n == 3
    # a missing value or zero baseline drops the pair
    assert paired_percent([1.0, None], [2.0, 3.0]).n == 1
    assert paired_percent([1.0, 1.0], [0.0, 2.0]).n == 1
    with pytest.raises(ValueError, match="length"):
        paired_percent([1.0], [1.0, 2.0])


def _run(ctrl: str, seed: int, err: float) -> dict[str, object]:
    m = {
        "tracking_error_m": {"mean": err, "peak": 2 * err},
        "yaw_rate_error_rad_s": {"mean": err / 10},
        "sideslip_error_rad": {"mean": err / 100},
    }
    return {
        "distribution": "gaussian",
        "peak_ts": 3,
        "controller": ctrl,
        "seed": seed,
        "metrics": m,
    }


def test_aggregate_table_is_paired_by_seed() -> None:
    runs = [_run("mpc", s, 1.0 + s) for s in range(4)] + [
        _run("um-ampc", s, 0.5 * (1.0 + s)) for s in range(4)
    ]
    table = aggregate(runs, baseline="mpc")
    assert [r["controller"] for r in table] == ["mpc", "um-ampc"]
    base, um = table
    assert base["tracking_mean"]["pct"] is None  # type: ignore[index]
    pct = um["tracking_mean"]["pct"]  # type: ignore[index]
    # exactly -50 % on every seed: zero-width interval although the values vary a lot
    assert pct["mean"] == pytest.approx(-50.0)
    assert pct["hi"] - pct["lo"] == pytest.approx(0.0, abs=1e-9)
    val = um["tracking_mean"]["value"]  # type: ignore[index]
    assert val["mean"] == pytest.approx(1.25)
    assert val["hi"] - val["lo"] > 1.0
    assert um["tracking_peak"]["pct_of_means"] == pytest.approx(-50.0)  # type: ignore[index]
