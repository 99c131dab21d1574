"""Adaptive prediction horizon: Eq. 8 (Np from speed, curvature and delay) and Eq. 7 (Nc)."""

from __future__ import annotations

import math

from hilbench.scenario.model import MAX_STEPS, HorizonConfig, steps_of

__all__ = ["adaptive_horizon", "eq8_periods", "horizon_bounds"]


def eq8_periods(cfg: HorizonConfig, *, vx: float, curvature: float, tau_s: float) -> float:
    """Eq. 8 unrounded: k1 Vx' + b1 + k2 C' + b2 + k3 tau' + b3, periods of the fitted Ts.

    Vx' = vx / vx_ref, C' = |curvature| / curvature_ref and tau' = tau / tau_ref (the
    normalisation the paper leaves open, see docs/modelling.md).
    """
    return (
        cfg.k1 * vx / cfg.vx_ref_mps
        + cfg.b1
        + cfg.k2 * abs(curvature) / cfg.curvature_ref_per_m
        + cfg.b2
        + cfg.k3 * max(tau_s, 0.0) / cfg.tau_ref_s
        + cfg.b3
    )


def horizon_bounds(cfg: HorizonConfig, ts: float | None = None) -> tuple[int, int]:
    """[lo, hi] of Np in periods of ``ts`` (None: ts_ref_s): [np_min, np_max] with
    ``scaling: paper``; [preview_min_s, preview_max_s] in periods with ``scaling: time``."""
    if cfg.scaling == "paper":
        return cfg.np_min, cfg.np_max
    t = cfg.ts_ref_s if ts is None else ts
    lo = min(MAX_STEPS, max(1, math.ceil(cfg.preview_min_s / t - 1e-9)))
    hi = max(lo, steps_of(cfg.preview_max_s, t))
    return lo, hi


def adaptive_horizon(
    cfg: HorizonConfig, *, vx: float, curvature: float, tau_s: float, ts: float | None = None
) -> tuple[int, int]:
    """Return (Np, Nc) in periods of ``ts`` (None: the fitted Ts, ``ts_ref_s``).

    ``scaling: paper``: Np = round(Eq. 8) periods of the run, clipped to [np_min, np_max]
    (with the defaults Np 17 at 10 ms, 22 at 30 ms and 29 at 60 ms, 120 km/h).
    ``scaling: time``: Eq. 8 counts periods of ts_ref_s, so the preview is Eq. 8 x ts_ref_s
    seconds; Np = round(Eq. 8 x ts_ref_s / ts), clipped to the preview bounds
    (:func:`horizon_bounds`).  Either way Nc = round(Np / n) in [1, Np].
    """
    raw = eq8_periods(cfg, vx=vx, curvature=curvature, tau_s=tau_s)
    if cfg.scaling == "time" and ts is not None and ts != cfg.ts_ref_s:
        raw = raw * cfg.ts_ref_s / ts
    lo, hi = horizon_bounds(cfg, ts)
    if not math.isfinite(raw):  # cannot happen within the scenario's bounds; never a crash
        raw = lo if raw < 0 else hi
    np_ = min(max(round(raw), lo), hi)
    nc = max(1, min(np_, round(np_ / cfg.n)))
    return np_, nc
