"""G's tanh double lane change (Gong et al., *MPC for Self-Driving Vehicles*, Chapter 5).

y(X) = dy1/2 (1 + tanh z1) - dy2/2 (1 + tanh z2),  z_i = 2.4/dx_i (X - Xs_i) - 1.2,
dx1 = 25, dx2 = 21.95, dy1 = 4.05, dy2 = 5.7, Xs1 = 27.19, Xs2 = 56.46 (all m).

The path rises to about 4.05 m around X = 40 and settles at dy1 - dy2 = -1.65 m.  With
tanh' = sech^2 = 1 - tanh^2 and (sech^2)' = -2 sech^2 tanh:

y'  = sum_i +-dy_i/2 a_i (1 - tanh^2 z_i),  a_i = 2.4/dx_i
y'' = sum_i -+dy_i a_i^2 (1 - tanh^2 z_i) tanh z_i
"""

from __future__ import annotations

import math

import numpy as np

from hilbench.errors import ConfigError
from hilbench.track.base import FloatArray, GraphTrack, Section

__all__ = ["TANH_PARAMS", "TanhDoubleLaneChange"]

TANH_PARAMS: dict[str, float] = {
    "dx1": 25.0,
    "dx2": 21.95,
    "dy1": 4.05,
    "dy2": 5.7,
    "xs1": 27.19,
    "xs2": 56.46,
}
"""G's parameters of the tanh double lane change, m."""

_SETTLED_X = 120.0  # the second change is within 1e-5 m of its final level from here on


class TanhDoubleLaneChange(GraphTrack):
    """G's tanh double-lane-change path from x_start = -lead_in to x_end = 120 + run_out.

    Sections: "lead-in" [x_start, 0), "change-1" [0, 50), "change-2" [50, 100), "run-out"
    [100, x_end).  From x = 120 on the residual slope is below 1.3e-5 (the run-out is straight
    for a controller); on the lead-in |y| < 2e-3 m.  Peak |curvature|: 0.0175 1/m in change-1,
    0.0271 1/m in change-2 (8.6 / 13.4 m/s^2 at 80 km/h, 19.4 / 30.1 m/s^2 at 120 km/h).
    """

    def __init__(self, lead_in: float = 100.0, run_out: float = 60.0) -> None:
        if not (math.isfinite(lead_in) and lead_in >= 0):
            raise ConfigError(f"lead_in: expected a length >= 0 m, got {lead_in}")
        if not (math.isfinite(run_out) and run_out >= 0):
            raise ConfigError(f"run_out: expected a length >= 0 m, got {run_out}")
        self.name = "tanh"
        self.x_start = -float(lead_in)
        self.x_end = _SETTLED_X + float(run_out)
        self.sections: tuple[Section, ...] = (
            Section("lead-in", self.x_start, 0.0),
            Section("change-1", 0.0, 50.0),
            Section("change-2", 50.0, 100.0),
            Section("run-out", 100.0, self.x_end),
        )
        p = TANH_PARAMS
        # (sign, dy, a = 2.4/dx, xs) of the two changes
        self._terms = (
            (1.0, p["dy1"], 2.4 / p["dx1"], p["xs1"]),
            (-1.0, p["dy2"], 2.4 / p["dx2"], p["xs2"]),
        )

    def _derivs(self, x: FloatArray | float) -> tuple[FloatArray, FloatArray, FloatArray]:
        xs = np.asarray(x, dtype=np.float64)
        y = np.zeros_like(xs)
        dy = np.zeros_like(xs)
        ddy = np.zeros_like(xs)
        for sign, h, a, x0 in self._terms:
            th = np.tanh(a * (xs - x0) - 1.2)
            sech2 = 1.0 - th * th
            y += sign * h / 2 * (1.0 + th)
            dy += sign * h / 2 * a * sech2
            ddy -= sign * h * a * a * sech2 * th
        return y, dy, ddy
