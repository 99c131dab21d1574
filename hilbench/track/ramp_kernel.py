"""The two smoothstep transitions of the ISO 3888 centre lines as one compiled loop
(``hilbench.kernels``): ``Iso3888Centreline._derivs`` and ``reference`` without the ~20 numpy
calls a step spent on them (the controller evaluates its whole horizon every period).  The
same formulas; sums over the two transitions in a fixed order, so the values agree with the
numpy form to rounding (tests/track/test_ramp_kernel.py)."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from hilbench.kernels import njit

__all__ = ["ramp_derivs", "ramp_reference"]

FloatArray = npt.NDArray[np.float64]


@njit
def ramp_derivs(
    x: FloatArray, ramps: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:  # pragma: no cover - compiled
    """y, y', y'' at the points ``x`` (1-D) of the transitions ``ramps`` (n, 4: xa, xb, ya,
    yb): y = ya_0 + sum_i (yb_i - ya_i) P((x - xa_i) / (xb_i - xa_i)), P the quintic
    smoothstep."""
    n = x.size
    y = np.empty(n)
    dy = np.empty(n)
    ddy = np.empty(n)
    y0 = ramps[0, 2]
    for k in range(n):
        sy, sdy, sddy = 0.0, 0.0, 0.0
        for i in range(ramps.shape[0]):
            xa, xb, ya, yb = ramps[i, 0], ramps[i, 1], ramps[i, 2], ramps[i, 3]
            length = xb - xa
            rise = yb - ya
            s = (x[k] - xa) * (1.0 / length)
            s = 0.0 if s < 0.0 else (1.0 if s > 1.0 else s)
            s2 = s * s
            t = 1.0 - s
            sy += rise * (s2 * s * (10.0 + s * (6.0 * s - 15.0)))
            sdy += rise / length * (30.0 * s2 * (t * t))
            sddy += rise / length**2 * (60.0 * s * t * (1.0 - 2.0 * s))
        y[k] = sy + y0
        dy[k] = sdy
        ddy[k] = sddy
    return y, dy, ddy


@njit
def ramp_reference(
    x: FloatArray, ramps: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:  # pragma: no cover - compiled
    """(y, heading atan(y'), curvature y'' / (1 + y'^2)^1.5) at ``x``."""
    y, dy, ddy = ramp_derivs(x, ramps)
    for k in range(x.size):
        d = dy[k]
        dy[k] = math.atan(d)
        ddy[k] = ddy[k] / (1.0 + d * d) ** 1.5
    return y, dy, ddy
