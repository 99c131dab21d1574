"""QuantileSketch and RunningStats against numpy."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hilbench.errors import ConfigError
from hilbench.metrics import QuantileSketch, RunningStats

QS = [0.001, 0.01, 0.1, 0.25, 0.5, 0.75, 0.9, 0.99, 0.999]
ALPHA = 1e-3


def _samples() -> dict[str, np.ndarray]:
    rng = np.random.default_rng(1234)
    return {
        "truncated-gaussian-delay": np.clip(rng.normal(0.03, 0.01, 20000), 0.0, 0.06),
        "lognormal": rng.lognormal(-3.0, 1.5, 20000),
        "signed": rng.normal(0.0, 2.0, 20000),
        "with-zeros": np.concatenate([np.zeros(3000), rng.exponential(0.02, 7000)]),
        "constant": np.full(500, 0.02),
    }


@pytest.mark.parametrize("name", list(_samples()))
def test_quantiles_within_relative_accuracy_of_numpy(name: str) -> None:
    x = _samples()[name]
    sk = QuantileSketch(ALPHA)
    for v in x:
        sk.add(float(v))
    assert sk.count == x.size
    assert sk.min == x.min() and sk.max == x.max()
    assert sk.mean == pytest.approx(float(np.mean(x)), rel=1e-12, abs=1e-15)
    for q in QS:
        est = sk.quantile(q)
        assert est is not None
        lower = float(np.quantile(x, q, method="lower"))
        assert abs(est - lower) <= ALPHA * abs(lower) + 1e-15, (q, est, lower)
        # and so within the same bound of numpy's default (linear) plus the order-stat gap
        higher = float(np.quantile(x, q, method="higher"))
        linear = float(np.quantile(x, q))
        assert abs(est - linear) <= ALPHA * abs(lower) + (higher - lower) + 1e-15
    assert sk.quantile(0.0) == x.min() and sk.quantile(1.0) == x.max()


def test_constant_input_is_exact() -> None:
    sk = QuantileSketch()
    for _ in range(100):
        sk.add(0.02)
    assert sk.quantile(0.5) == 0.02 and sk.quantile(0.99) == 0.02


def test_merge_equals_single_stream_and_is_deterministic() -> None:
    x = _samples()["lognormal"]
    whole, a, b = QuantileSketch(), QuantileSketch(), QuantileSketch()
    for v in x:
        whole.add(float(v))
    for v in x[:7000]:
        a.add(float(v))
    for v in x[7000:]:
        b.add(float(v))
    a.merge(b)
    assert a.count == whole.count and a.bins == whole.bins
    assert [a.quantile(q) for q in QS] == [whole.quantile(q) for q in QS]
    assert a.mean == pytest.approx(whole.mean, rel=1e-14)
    with pytest.raises(ConfigError):
        a.merge(QuantileSketch(0.01))


@pytest.mark.slow
def test_memory_is_bounded() -> None:
    sk = QuantileSketch(ALPHA, max_bins=4096)  # 4096 buckets span 3.5 decades at 0.1 %
    x = np.logspace(-9, 9, 50001)  # 18 decades: ~20700 buckets without the cap
    for v in x:
        sk.add(float(v))
    assert sk.bins <= 4096
    for q in (0.9, 0.99, 0.999):  # the high quantiles keep their accuracy
        exact = float(np.quantile(x, q, method="lower"))
        est = sk.quantile(q)
        assert est is not None and abs(est - exact) <= ALPHA * exact
    low = sk.quantile(0.5)  # collapsed into the lowest kept bucket: only ever overestimated
    assert low is not None and low > float(np.quantile(x, 0.5, method="lower"))


def test_sketch_edge_cases() -> None:
    sk = QuantileSketch()
    assert sk.quantile(0.5) is None and sk.mean is None and sk.max is None
    with pytest.raises(ConfigError):
        sk.add(math.nan)
    with pytest.raises(ConfigError):
        sk.quantile(1.5)
    with pytest.raises(ConfigError):
        QuantileSketch(0.0)


def test_running_stats_known_values() -> None:
    st = RunningStats()
    assert st.summary() == {"mean": None, "peak": None, "rms": None, "signed_mean": None}
    for v in (3.0, -4.0, 0.0, 1.0):
        st.add(v)
    assert st.count == 4
    assert st.mean == pytest.approx(2.0)
    assert st.signed_mean == pytest.approx(0.0)
    assert st.peak == 4.0
    assert st.rms == pytest.approx(math.sqrt(26.0 / 4.0))
    other = RunningStats()
    other.add(-10.0)
    st.merge(other)
    assert (st.count, st.peak) == (5, 10.0)
    assert st.signed_mean == pytest.approx(-2.0)
    with pytest.raises(ConfigError):
        st.add(math.inf)


def test_running_stats_compensated_sum() -> None:
    st = RunningStats()
    for _ in range(100000):
        st.add(0.1)
    assert st.mean == 0.1 and st.rms == pytest.approx(0.1, rel=1e-15)
