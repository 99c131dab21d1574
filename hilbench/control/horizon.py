"""Adaptive prediction horizon: Eq. 8 (Np from speed, curvature and delay) and Eq. 7 (Nc)."""

from __future__ import annotations

import math

from hilbench.scenario.model import HorizonConfig

__all__ = ["adaptive_horizon"]


def adaptive_horizon(
    cfg: HorizonConfig, *, vx: float, curvature: float, tau_s: float
) -> tuple[int, int]:
    """Return (Np, Nc).

    Np = k1 Vx' + b1 + k2 C' + b2 + k3 tau' + b3 with Vx' = vx / vx_ref, C' = |curvature| /
    curvature_ref and tau' = tau / tau_ref (the normalisation the paper leaves open, see
    docs/modelling.md), rounded and clipped to [np_min, np_max]; Nc = round(Np / n) >= 1.
    With the defaults this gives Np 17 at 10 ms, 22 at 30 ms and 29 at 60 ms, 120 km/h.
    """
    raw = (
        cfg.k1 * vx / cfg.vx_ref_mps
        + cfg.b1
        + cfg.k2 * abs(curvature) / cfg.curvature_ref_per_m
        + cfg.b2
        + cfg.k3 * max(tau_s, 0.0) / cfg.tau_ref_s
        + cfg.b3
    )
    if not math.isfinite(raw):  # cannot happen within the scenario's bounds; never a crash
        raw = cfg.np_min if raw < 0 else cfg.np_max
    np_ = min(max(round(raw), cfg.np_min), cfg.np_max)
    nc = max(1, min(np_, round(np_ / cfg.n)))
    return np_, nc
