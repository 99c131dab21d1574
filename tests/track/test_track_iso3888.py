"""ISO 3888-2 tracks: lane numbers, continuity, analytic derivatives, the followable path."""

from __future__ import annotations

import numpy as np
import pytest

from hilbench.errors import ConfigError
from hilbench.track import (
    DLC_BOUNDARIES,
    FloatArray,
    Iso3888Centreline,
    Iso3888Followable,
    Iso3888Layout,
    Track,
)

KMH = 1 / 3.6


@pytest.fixture(scope="module")
def centre() -> Iso3888Centreline:
    return Iso3888Centreline()


@pytest.fixture(scope="module")
def follow80() -> Iso3888Followable:
    return Iso3888Followable(speed_mps=80 * KMH)


@pytest.fixture(scope="module")
def follow60() -> Iso3888Followable:
    return Iso3888Followable(speed_mps=60 * KMH)


def fd_check(track: Track, xs: FloatArray, h: float = 1e-3) -> None:
    """Heading and curvature equal central finite differences of y."""
    y_m, y_0, y_p = track.y(xs - h), track.y(xs), track.y(xs + h)
    d1 = (y_p - y_m) / (2 * h)
    d2 = (y_p - 2 * y_0 + y_m) / h**2
    np.testing.assert_allclose(np.tan(track.heading(xs)), d1, atol=2e-6)
    np.testing.assert_allclose(track.curvature(xs), d2 / (1 + d1**2) ** 1.5, atol=2e-5)


def continuity_check(track: Track, points: FloatArray, eps: float = 1e-7) -> None:
    """y, heading and curvature have no jumps at ``points``."""
    for f, tol in ((track.y, 1e-6), (track.heading, 1e-6), (track.curvature, 1e-5)):
        np.testing.assert_allclose(f(points - eps), f(points + eps), atol=tol)


def test_layout_numbers_for_a_1_8_m_car() -> None:
    lay = Iso3888Layout(1.8)
    np.testing.assert_allclose(lay.widths, (2.23, 2.80, 3.00), atol=1e-12)
    np.testing.assert_allclose(lay.centres, (0.0, 3.515, 0.385), atol=1e-12)
    g1, g3, g5 = lay.gates()
    np.testing.assert_allclose([g1.half, g3.half, g5.half], [0.215, 0.5, 0.6], atol=1e-12)
    assert (g3.x0, g3.x1) == (25.5, 36.5)


def test_layout_wide_car_lane_5_uses_the_1_3w_rule() -> None:
    w1, w3, w5 = Iso3888Layout(2.4).widths
    assert w5 == pytest.approx(1.3 * 2.4 + 0.25)
    assert w1 == pytest.approx(2.89) and w3 == pytest.approx(3.4)


def test_centreline_levels_sections_and_extent(centre: Iso3888Centreline) -> None:
    assert isinstance(centre, Track)
    assert centre.x_start == -100.0 and centre.x_end == 121.0
    np.testing.assert_allclose(centre.y(np.array([-100.0, 0.0, 12.0])), 0.0, atol=1e-15)
    np.testing.assert_allclose(centre.y(np.array([25.5, 31.0, 36.5])), 3.515, atol=1e-12)
    np.testing.assert_allclose(centre.y(np.array([49.0, 55.0, 121.0])), 0.385, atol=1e-12)
    names = [s.name for s in centre.sections]
    assert names == ["lead-in", "1", "2", "3", "4", "5", "run-out"]
    bounds = [s.x0 for s in centre.sections] + [centre.sections[-1].x1]
    assert bounds == [-100.0, *DLC_BOUNDARIES, 121.0]


def test_centreline_is_continuous_and_derivatives_match(centre: Iso3888Centreline) -> None:
    continuity_check(centre, np.array(DLC_BOUNDARIES))
    fd_check(centre, np.linspace(-5.0, 70.0, 1501))


def test_centreline_peak_curvature_needs_far_more_than_mu_g(centre: Iso3888Centreline) -> None:
    xs = np.arange(12.0, 25.5, 1e-3)
    peak = np.max(np.abs(centre.curvature(xs)))
    assert peak == pytest.approx(0.10498, abs=1e-4)
    assert peak * (120 * KMH) ** 2 > 10 * 0.85 * 9.81


def test_scalar_and_shape_are_preserved(centre: Iso3888Centreline) -> None:
    assert centre.y(31.0).shape == ()
    assert float(centre.y(31.0)) == pytest.approx(3.515)
    grid = np.linspace(0.0, 60.0, 12).reshape(3, 4)
    assert centre.curvature(grid).shape == (3, 4)


def test_bad_lengths_raise_config_error() -> None:
    with pytest.raises(ConfigError, match="lead_in"):
        Iso3888Centreline(lead_in=-1.0)
    with pytest.raises(ConfigError, match="vehicle_width"):
        Iso3888Layout(0.0)
    with pytest.raises(ConfigError, match="speed_mps"):
        Iso3888Followable(speed_mps=0.0)


def gate_slack(track: Track, width: float = 1.8) -> float:
    """Least distance (m) of the vehicle centre to a gate bound, on a 1 mm grid (< 0: hit)."""
    worst = np.inf
    for gate in Iso3888Layout(width).gates():
        y = track.y(np.arange(gate.x0, gate.x1 + 5e-4, 1e-3))
        worst = min(worst, float(np.min(y - gate.lo)), float(np.min(gate.hi - y)))
    return worst


def test_centreline_passes_the_gates(centre: Iso3888Centreline) -> None:
    assert gate_slack(centre) == pytest.approx(0.215)


def test_followable_passes_gates_and_limits_at_a_feasible_speed(
    follow60: Iso3888Followable,
) -> None:
    v = 60 * KMH
    assert follow60.accel_limit == pytest.approx(0.8 * 0.85 * 9.81)
    assert follow60.feasible
    assert gate_slack(follow60) > 0.0
    assert follow60.peak_lateral_accel(v) <= follow60.accel_limit
    # the steering-rate term is a small-slope bound on y''': the exact rate is within 1 %
    assert follow60.peak_steer_rate(v) <= 0.296 * 1.01


def test_followable_at_80_kmh_keeps_gates_and_reports_the_peak(
    follow80: Iso3888Followable,
) -> None:
    v = 80 * KMH
    assert gate_slack(follow80) > 0.0
    # no path through the gates exists within 0.8 mu g at 80 km/h (s* > 1): reported, not hidden
    assert not follow80.feasible
    assert follow80.min_demand_ratio > 1.0
    peak = follow80.peak_lateral_accel(v)
    assert peak > follow80.accel_limit
    # ... and the path asks for no more than 1.01 s* times the limit (+ sampling)
    assert peak <= 1.01 * follow80.min_demand_ratio * follow80.accel_limit * 1.002
    assert peak == pytest.approx(10.40, abs=0.05)
    # the same geometry at 120 km/h asks 1.5^2 as much
    assert follow80.peak_lateral_accel(120 * KMH) == pytest.approx(peak * 2.25)


def test_no_path_meets_0_8_mu_g_at_80_kmh_even_without_rate_limit() -> None:
    track = Iso3888Followable(speed_mps=80 * KMH, steer_rate_max=None)
    # the LP lower bound: 10.09 m/s^2 at 80 km/h, 1.51 x 0.8 mu g
    assert track.min_demand_ratio == pytest.approx(1.513, abs=0.01)
    assert gate_slack(track) > 0.0


def test_followable_is_smooth_and_derivatives_match(follow80: Iso3888Followable) -> None:
    knots = np.arange(-40.0, 102.0, 1.0)
    continuity_check(follow80, knots)
    fd_check(follow80, np.linspace(-45.0, 105.0, 3001))
    assert float(follow80.y(-100.0)) == 0.0 and float(follow80.heading(-40.5)) == 0.0
    assert float(follow80.curvature(101.5)) == 0.0
    assert float(follow80.y(121.0)) == pytest.approx(0.385, abs=0.02)


@pytest.mark.slow
def test_followable_is_deterministic_and_cached() -> None:
    from hilbench.track.iso3888 import _followable_fit

    a = Iso3888Followable(speed_mps=70 * KMH)
    assert Iso3888Followable(speed_mps=70 * KMH).spline is a.spline  # cached
    _followable_fit.cache_clear()
    b = Iso3888Followable(speed_mps=70 * KMH)
    assert b.spline is not a.spline
    np.testing.assert_array_equal(a.spline.coef, b.spline.coef)
    assert not a.spline.coef.flags.writeable
