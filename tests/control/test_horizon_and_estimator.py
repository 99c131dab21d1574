"""Eq. 8 horizon and the online delay estimate from SBW feedback."""

from __future__ import annotations

import numpy as np
import pytest

from hilbench.control.delay_estimator import DelayEstimator
from hilbench.delay.types import ArrivalReport, DelayFeedback, LatchReport
from hilbench.scenario.controller import adaptive_horizon
from hilbench.scenario.model import DelayEstimatorConfig, HorizonConfig


@pytest.mark.parametrize(("tau_ms", "expected"), [(10, 17), (30, 22), (60, 29)])
def test_eq8_reading_gives_the_papers_horizon_range(tau_ms: float, expected: int) -> None:
    np_, nc = adaptive_horizon(
        HorizonConfig(scaling="paper"), vx=120 / 3.6, curvature=0.0, tau_s=tau_ms / 1e3
    )
    assert np_ == expected
    assert nc == round(expected / 4)


def test_horizon_is_clipped() -> None:
    cfg = HorizonConfig(scaling="paper", np_min=5, np_max=25)
    assert adaptive_horizon(cfg, vx=33.3, curvature=0, tau_s=1.0)[0] == 25
    assert adaptive_horizon(cfg.model_copy(update={"b1": -100}), vx=1, curvature=0, tau_s=0)[0] == 5


def _latch(k: int, age: int, ts: float = 0.02) -> LatchReport:
    return LatchReport(
        latched_s=k * ts, seq=k - age, sent_s=(k - age) * ts, arrived_s=(k - age) * ts + 0.001
    )


def test_estimator_recovers_ages_bound_and_weights() -> None:
    est = DelayEstimator(0.02, DelayEstimatorConfig(window=10, quantile=0.9, ceiling_steps=4))
    assert est.bound_steps() == 0
    np.testing.assert_array_equal(est.age_weights(2), [1, 0, 0])
    ages = [1, 2, 2, 3, 1, 2, 2, 2, 1, 6]  # 6 folds into the ceiling 4
    est.update(DelayFeedback(latches=tuple(_latch(10 + i, a) for i, a in enumerate(ages))))
    assert est.observed == 10
    assert est.bound_steps() == 3
    np.testing.assert_allclose(est.age_weights(3), [0, 0.3, 0.5, 0.2])
    assert est.median_age() == 2
    # the window slides: ten more of age 1 replace everything
    est.update(DelayFeedback(latches=tuple(_latch(30 + i, 1) for i in range(10))))
    np.testing.assert_allclose(est.age_weights(3), [0, 1, 0, 0])


def test_estimator_recovers_network_delay_per_command() -> None:
    est = DelayEstimator(0.02, DelayEstimatorConfig())
    reps = tuple(
        ArrivalReport(seq=i, sent_s=0.02 * i, arrived_s=0.02 * i + 0.001 * i) for i in range(20)
    )
    est.update(DelayFeedback(arrivals=reps))
    for i in range(20):
        assert est.recovered[i] == pytest.approx(0.001 * i, abs=1e-12)
    assert est.last_network_delay_s == pytest.approx(0.019)
