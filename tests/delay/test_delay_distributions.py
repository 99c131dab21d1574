"""Delay samplers: distribution (KS), clipping, determinism, means, defaults."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, stats

from hilbench.delay import (
    ConstantDelay,
    DelaySampler,
    ExponentialDelay,
    GaussianDelay,
    NoDelay,
    RayleighDelay,
    UniformDelay,
    make_sampler,
    sampler_kinds,
)
from hilbench.errors import ConfigError
from hilbench.scenario.model import DelayConfig

TS = 0.02
PEAK = 3 * TS
N = 100_000
CONTINUOUS = ["gaussian", "uniform", "exponential", "rayleigh"]


def sampler(kind: str, clip: str, peak_ts: float = 3.0) -> DelaySampler:
    cfg = DelayConfig(kind=kind, peak_ts=peak_ts, clip=clip)  # type: ignore[arg-type]
    return make_sampler(cfg, ts=TS, base_dir=None)


def rng(seed: int = 12345) -> np.random.Generator:
    return np.random.Generator(np.random.PCG64(seed))


@pytest.mark.parametrize("kind", CONTINUOUS)
def test_truncated_draws_follow_the_cdf(kind: str) -> None:
    s = sampler(kind, "truncate")
    x = s.draw_many(rng(), N)
    assert np.all((x >= 0.0) & (x <= PEAK))
    assert stats.kstest(x, s.cdf).pvalue > 0.01


@pytest.mark.parametrize("kind", CONTINUOUS)
def test_saturated_draws_have_atoms_and_the_cdf_between(kind: str) -> None:
    s = sampler(kind, "saturate")
    x = s.draw_many(rng(7), N)
    assert np.all((x >= 0.0) & (x <= PEAK))
    # atoms: mass F(0) at 0 and 1 - F(peak-) at peak, within 5 binomial sigmas
    m0 = float(s.cdf(0.0))
    m_peak = 1.0 - float(s.cdf(np.nextafter(PEAK, 0.0)))
    for frac, mass in ((np.mean(x == 0.0), m0), (np.mean(x == PEAK), m_peak)):
        assert abs(frac - mass) <= 5 * math.sqrt(mass * (1 - mass) / N) + 1e-12
    # between the atoms: the conditional cdf
    inner = x[(x > 0.0) & (x < PEAK)]
    lo, hi = m0, 1.0 - m_peak

    def cond(v: np.ndarray) -> np.ndarray:
        out: np.ndarray = (s.cdf(v) - lo) / (hi - lo)
        return out

    assert stats.kstest(inner, cond).pvalue > 0.01


def test_saturate_atom_masses_are_the_expected_ones() -> None:
    # exponential scale peak/3: P(X > peak) = e^-3; rayleigh scale peak/3: e^-4.5
    e = sampler("exponential", "saturate")
    r = sampler("rayleigh", "saturate")
    assert 1 - float(e.cdf(np.nextafter(PEAK, 0))) == pytest.approx(math.exp(-3), rel=1e-6)
    assert 1 - float(r.cdf(np.nextafter(PEAK, 0))) == pytest.approx(math.exp(-4.5), rel=1e-6)
    g = sampler("gaussian", "saturate")
    assert float(g.cdf(0.0)) == pytest.approx(stats.norm.cdf(-3), rel=1e-9)


def test_cdfs_agree_with_scipy_truncated_distributions() -> None:
    xs = np.linspace(-0.01, PEAK + 0.01, 301)
    mu, sd = PEAK / 2, PEAK / 6
    ref = stats.truncnorm.cdf(xs, (0 - mu) / sd, (PEAK - mu) / sd, loc=mu, scale=sd)
    np.testing.assert_allclose(sampler("gaussian", "truncate").cdf(xs), ref, atol=1e-12)
    ref = stats.truncexpon.cdf(xs, PEAK / (PEAK / 3), scale=PEAK / 3)
    np.testing.assert_allclose(sampler("exponential", "truncate").cdf(xs), ref, atol=1e-12)
    ray = stats.rayleigh(scale=PEAK / 3)
    ref = np.clip(ray.cdf(np.clip(xs, 0, PEAK)) / ray.cdf(PEAK), 0, 1)
    np.testing.assert_allclose(sampler("rayleigh", "truncate").cdf(xs), ref, atol=1e-12)
    ref = stats.uniform.cdf(xs, 0, PEAK)
    np.testing.assert_allclose(sampler("uniform", "truncate").cdf(xs), ref, atol=1e-12)


@pytest.mark.parametrize("clip", ["truncate", "saturate"])
@pytest.mark.parametrize("kind", [*CONTINUOUS, "none", "constant"])
def test_draw_many_equals_successive_draws(kind: str, clip: str) -> None:
    extra = {"value_s": 0.01} if kind == "constant" else {}
    cfg = DelayConfig(kind=kind, peak_ts=1.5, clip=clip, **extra)  # type: ignore[arg-type]
    s = make_sampler(cfg, ts=TS, base_dir=None)
    a, b = rng(99), rng(99)
    many = s.draw_many(a, 5000)
    one = np.array([s.draw(b) for _ in range(5000)])
    np.testing.assert_array_equal(many, one)
    assert a.bit_generator.state == b.bit_generator.state  # same stream position after
    assert s.draw(a) == s.draw(b)


def test_truncated_gaussian_peak_3ts_has_mean_peak_over_2() -> None:
    s = sampler("gaussian", "truncate")
    assert s.mean() == pytest.approx(PEAK / 2, abs=1e-15)
    x = s.draw_many(rng(2020), N)
    # truncation at +-3 sigma keeps it symmetric; std of the truncated law is
    # sigma sqrt(1 - 6 phi(3) / (2 Phi(3) - 1)) = 0.9865 sigma, so 5 standard errors:
    sigma_t = PEAK / 6 * math.sqrt(1 - 6 * stats.norm.pdf(3) / (2 * stats.norm.cdf(3) - 1))
    assert np.std(x) == pytest.approx(sigma_t, rel=0.01)
    assert abs(np.mean(x) - PEAK / 2) < 5 * sigma_t / math.sqrt(N)


@pytest.mark.parametrize("clip", ["truncate", "saturate"])
@pytest.mark.parametrize("kind", CONTINUOUS)
def test_mean_is_exact(kind: str, clip: str) -> None:
    s = sampler(kind, clip)
    # E[X] = int_0^peak (1 - G(x)) dx for X in [0, peak]
    ref, _ = integrate.quad(lambda v: 1.0 - float(s.cdf(v)), 0.0, PEAK, limit=200)
    assert s.mean() == pytest.approx(ref, rel=1e-7)
    x = s.draw_many(rng(3), N)
    assert abs(np.mean(x) - s.mean()) < 5 * np.std(x) / math.sqrt(N)


def test_unclipped_means() -> None:
    assert ExponentialDelay(0.01).mean() == pytest.approx(0.01)
    assert RayleighDelay(0.01).mean() == pytest.approx(0.01 * math.sqrt(math.pi / 2))
    assert UniformDelay(0.01, 0.03).mean() == pytest.approx(0.02)
    # a gaussian without a peak is still truncated at 0
    g = GaussianDelay(0.0, 0.01)
    assert g.mean() == pytest.approx(0.01 * math.sqrt(2 / math.pi))
    assert np.all(g.draw_many(rng(), 1000) >= 0.0)


def test_defaults_come_from_the_peak() -> None:
    g = sampler("gaussian", "truncate")
    assert isinstance(g, GaussianDelay)
    assert (g.mu, g.sigma) == pytest.approx((PEAK / 2, PEAK / 6))
    u = sampler("uniform", "truncate")
    assert isinstance(u, UniformDelay) and (u.low, u.high) == pytest.approx((0.0, PEAK))
    for kind in ("exponential", "rayleigh"):
        s = sampler(kind, "truncate")
        assert isinstance(s, ExponentialDelay | RayleighDelay)
        assert s.scale == pytest.approx(PEAK / 3)
    assert g.peak == pytest.approx(PEAK)
    p = make_sampler(
        DelayConfig(kind="gaussian", peak_s=0.05, mean_s=0.01, std_s=0.02), ts=TS, base_dir=None
    )
    assert isinstance(p, GaussianDelay) and (p.mu, p.sigma, p.peak) == (0.01, 0.02, 0.05)


def test_none_and_constant_consume_no_random_numbers() -> None:
    r = rng()
    before = r.bit_generator.state
    assert NoDelay().draw(r) == 0.0
    c = make_sampler(DelayConfig(kind="constant", value_s=0.013), ts=TS, base_dir=None)
    assert c.draw(r) == 0.013 and c.mean() == 0.013
    assert r.bit_generator.state == before
    np.testing.assert_array_equal(c.cdf(np.array([0.012, 0.013])), [0.0, 1.0])
    sat = ConstantDelay(0.1, peak=0.05, clip="saturate")
    assert sat.draw(r) == 0.05


def test_configuration_errors() -> None:
    with pytest.raises(ConfigError, match=r"delay\.scale_s: not used by kind 'gaussian'"):
        make_sampler(DelayConfig(kind="gaussian", peak_ts=1, scale_s=0.01), ts=TS, base_dir=None)
    with pytest.raises(ConfigError, match="no draw would be accepted"):
        ConstantDelay(0.1, peak=0.05, clip="truncate")
    with pytest.raises(ConfigError, match="redraw forever"):
        GaussianDelay(1.0, 0.01, peak=0.05)
    with pytest.raises(ConfigError, match="ts"):
        make_sampler(DelayConfig(kind="none"), ts=0.0, base_dir=None)
    with pytest.raises(ConfigError, match="low_s < high_s"):
        make_sampler(DelayConfig(kind="uniform", low_s=0.05, peak_s=0.04), ts=TS, base_dir=None)
    assert sampler_kinds() == (
        "constant",
        "exponential",
        "gaussian",
        "none",
        "rayleigh",
        "trace",
        "uniform",
    )


def test_same_seed_same_delays() -> None:
    s = sampler("rayleigh", "truncate")
    np.testing.assert_array_equal(s.draw_many(rng(5), 100), s.draw_many(rng(5), 100))
    assert not np.array_equal(s.draw_many(rng(5), 100), s.draw_many(rng(6), 100))


def test_draw_many_rewinds_exactly_at_low_acceptance() -> None:
    # acceptance ~5 %: short blocks (the refill branch) and the rewind are both exercised
    s = GaussianDelay(0.05, 0.05, peak=0.01)
    a, b = rng(11), rng(11)
    many = np.concatenate([s.draw_many(a, n) for n in range(1, 40)])
    one = np.array([s.draw(b) for _ in range(len(many))])
    np.testing.assert_array_equal(many, one)
    assert a.bit_generator.state == b.bit_generator.state
