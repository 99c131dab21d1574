"""The preview check: a horizon that looks less far ahead than a stated minimum gets a warning.

The horizons count periods, so a scenario that halves Ts without touching them halves the
preview (docs/modelling.md, "Horizons in seconds").  :func:`preview_warnings` says so in one
line per horizon; the loader emits each as a :class:`HorizonWarning` (not an error: a short
horizon is a legitimate experiment).
"""

from __future__ import annotations

import warnings

from hilbench.scenario.controller import adaptive_horizon
from hilbench.scenario.model import Scenario

__all__ = ["MIN_PREVIEW_M", "MIN_PREVIEW_S", "HorizonWarning", "preview_warnings", "warn_preview"]

MIN_PREVIEW_S = 0.4
"""Shortest preview Np Ts without a warning, s: the paper's own (Np 20 at 20 ms).  Measured on
the followable ISO 3888-2 path without delay (MPC, docs/modelling.md): 0.4 s tracks within
1 cm up to 80 km/h; half of it (Np 20 at Ts 0.01) gives 0.97 m at 80 km/h."""
MIN_PREVIEW_M = 5.0
"""Shortest preview distance Np Ts v without a warning, m (a car length and a half)."""


class HorizonWarning(UserWarning):
    """A prediction horizon previews less than MIN_PREVIEW_S or MIN_PREVIEW_M."""


def preview_warnings(scn: Scenario, source: str = "<scenario>") -> list[str]:
    """One line per short horizon of the scenario's controller (empty when none is short).

    A fixed horizon (MPC, delay predictor) is checked as resolved; the adaptive one (AMPC,
    UM-AMPC) on a straight at the scenario's speed and delay peak (0 without a peak).
    """
    cfg, ts, v = scn.controller, scn.ts_s, scn.vx_mps
    if cfg.kind in ("ampc", "um-ampc"):
        tau = scn.delay.peak(ts) or 0.0
        np_, _ = adaptive_horizon(cfg.horizon, vx=v, curvature=0.0, tau_s=tau, ts=ts)
        what = f"Eq. 8 gives Np {np_} on a straight at {tau * 1e3:g} ms delay"
        field = "controller.horizon"
    else:
        np_ = cfg.horizons(ts)[0]
        what = f"Np {np_}"
        field = "controller.np_s" if cfg.np_s is not None else "controller.np"
    t, d = np_ * ts, np_ * ts * v
    if t >= MIN_PREVIEW_S - 1e-9 and d >= MIN_PREVIEW_M - 1e-9:
        return []
    return [
        f"{source}: {field}: WARNING: {what} at Ts {ts:g} s previews {t:.2f} s / {d:.1f} m, "
        f"less than {MIN_PREVIEW_S:g} s / {MIN_PREVIEW_M:g} m; tracking may degrade "
        "(give horizons in seconds: controller.np_s / nc_s, horizon.scaling: time)"
    ]


def warn_preview(scn: Scenario, source: str) -> None:
    """Emit :func:`preview_warnings` as HorizonWarning (printed once per message)."""
    for line in preview_warnings(scn, source):
        warnings.warn(HorizonWarning(line), stacklevel=3)
