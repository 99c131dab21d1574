"""The ISO 3888-2 double lane change (the paper's Table 1): its gates and two reference paths.

Ground frame: x along the test lane (m), y to the left (m); the first lane change goes left.
Section boundaries x = 0, 12, 25.5, 36.5, 49, 61 (sections 1..5 of 12, 13.5, 11, 12.5, 12 m).
Lane widths for a vehicle of width w: w1 = 1.1 w + 0.25, w3 = w + 1, w5 = max(1.3 w + 0.25, 3);
lane centres y1 = 0, y3 = w1/2 + 1 + w3/2, y5 = (w5 - w1)/2 (right edges of lanes 1 and 5
aligned).  For w = 1.8: widths 2.23, 2.80, 3.00 m, y3 = 3.515 m, y5 = 0.385 m.

* :class:`Iso3888Centreline` is the centre line of the lanes (the paper's target), with quintic
  transitions over sections 2 and 4.
* :class:`Iso3888Followable` is a path through the same gates that a car can follow at a given
  speed, or the least demanding one if none can (see docs/track-and-delay.md).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy import sparse

from hilbench import kernels
from hilbench.errors import ConfigError, SolverError
from hilbench.track import ramp_kernel
from hilbench.track.base import FloatArray, Section

__all__ = [
    "DLC_BOUNDARIES",
    "Gate",
    "Iso3888Centreline",
    "Iso3888Followable",
    "Iso3888Layout",
    "UniformQuinticSpline",
]

DLC_BOUNDARIES: tuple[float, ...] = (0.0, 12.0, 25.5, 36.5, 49.0, 61.0)
"""x of the section boundaries of the double lane change, m."""


def _as_array(x: FloatArray | float) -> FloatArray:
    return np.asarray(x, dtype=np.float64)


def smoothstep5(s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Quintic smoothstep P(s) = 10 s^3 - 15 s^4 + 6 s^5 on s clipped to [0, 1], with P', P''.

    P(0) = 0, P(1) = 1 and P', P'' vanish at both ends, so a transition built from it joins
    straight lines with continuous heading and curvature.
    """
    s = np.clip(s, 0.0, 1.0)
    p = s**3 * (10.0 - 15.0 * s + 6.0 * s * s)
    dp = 30.0 * s * s * (1.0 - s) ** 2
    ddp = 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s)
    return p, dp, ddp


@dataclass(frozen=True, slots=True)
class Gate:
    """A cone lane: for ``x0 <= x <= x1`` the vehicle centre must satisfy |y - centre| <= half."""

    name: str
    x0: float
    x1: float
    centre: float
    half: float

    @property
    def lo(self) -> float:
        return self.centre - self.half

    @property
    def hi(self) -> float:
        return self.centre + self.half


@dataclass(frozen=True, slots=True)
class Iso3888Layout:
    """Lane widths and centres of ISO 3888-2 for a vehicle of width ``vehicle_width`` (m)."""

    vehicle_width: float = 1.8

    def __post_init__(self) -> None:
        if not (math.isfinite(self.vehicle_width) and self.vehicle_width > 0):
            raise ConfigError(f"vehicle_width: expected a width > 0 m, got {self.vehicle_width}")

    @property
    def widths(self) -> tuple[float, float, float]:
        """Lane widths (w1, w3, w5) of sections 1, 3, 5, m."""
        w = self.vehicle_width
        return 1.1 * w + 0.25, w + 1.0, max(1.3 * w + 0.25, 3.0)

    @property
    def centres(self) -> tuple[float, float, float]:
        """Lane centres (y1, y3, y5) of sections 1, 3, 5, m."""
        w1, w3, w5 = self.widths
        return 0.0, w1 / 2 + 1.0 + w3 / 2, (w5 - w1) / 2

    def gates(self) -> tuple[Gate, Gate, Gate]:
        """The three lanes as bounds on the vehicle centre: half = lane width/2 - w/2."""
        b = DLC_BOUNDARIES
        (w1, w3, w5), (y1, y3, y5) = self.widths, self.centres
        half = [(wi - self.vehicle_width) / 2 for wi in (w1, w3, w5)]
        return (
            Gate("1", b[0], b[1], y1, half[0]),
            Gate("3", b[2], b[3], y3, half[1]),
            Gate("5", b[4], b[5], y5, half[2]),
        )


def _dlc_sections(x_start: float, x_end: float) -> tuple[Section, ...]:
    b = DLC_BOUNDARIES
    inner = tuple(Section(str(i + 1), b[i], b[i + 1]) for i in range(5))
    return (Section("lead-in", x_start, b[0]), *inner, Section("run-out", b[5], x_end))


def _check_lengths(lead_in: float, run_out: float) -> None:
    if not (math.isfinite(lead_in) and lead_in >= 0):
        raise ConfigError(f"lead_in: expected a length >= 0 m, got {lead_in}")
    if not (math.isfinite(run_out) and run_out >= 0):
        raise ConfigError(f"run_out: expected a length >= 0 m, got {run_out}")


class Iso3888Centreline:
    """The centre line of the ISO 3888-2 lanes: the paper's target path.

    y = y1 = 0 on the lead-in and section 1, y3 in section 3, y5 in section 5 and the run-out;
    over sections 2 and 4: y = ya + (yb - ya) P((x - xa) / (xb - xa)) with the quintic
    smoothstep P (zero slope and curvature at both ends).  Peak |curvature| for w = 1.8:
    0.1050 1/m in section 2, 0.1095 1/m in section 4 (51.8 / 54.1 m/s^2 at 80 km/h, 116.6 /
    121.6 m/s^2 at 120 km/h): far above mu g, as the paper's target is the centre line.
    """

    def __init__(
        self, vehicle_width: float = 1.8, lead_in: float = 100.0, run_out: float = 60.0
    ) -> None:
        _check_lengths(lead_in, run_out)
        self.layout = Iso3888Layout(vehicle_width)
        self.name = "iso3888-centreline"
        self.x_start = -float(lead_in)
        self.x_end = DLC_BOUNDARIES[5] + float(run_out)
        self.sections = _dlc_sections(self.x_start, self.x_end)
        y1, y3, y5 = self.layout.centres
        b = DLC_BOUNDARIES
        # (xa, xb, ya, yb) of the two transitions
        self._ramps = ((b[1], b[2], y1, y3), (b[3], b[4], y3, y5))

    def _ramp_arrays(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(xa, 1 / length) as (2, 1) columns and the (3, 2) weights of P, P', P'' in y, y',
        y'' of the two transitions; rebuilt when ``_ramps`` is replaced (subclasses)."""
        cached: tuple[object, tuple[FloatArray, FloatArray, FloatArray]] | None = getattr(
            self, "_ramp_cache", None
        )
        if cached is not None and cached[0] is self._ramps:
            return cached[1]
        r = np.array(self._ramps, dtype=np.float64)  # (2, 4): xa, xb, ya, yb
        length = r[:, 1] - r[:, 0]
        rise = r[:, 3] - r[:, 2]
        arrays = (
            r[:, :1].copy(),
            (1.0 / length)[:, None],
            np.stack([rise, rise / length, rise / length**2]),
        )
        self._ramp_cache = (self._ramps, arrays)
        return arrays

    def _ramp_table(self) -> FloatArray:
        """``_ramps`` as an (n, 4) array (cached like ``_ramp_arrays``)."""
        cached: tuple[object, FloatArray] | None = getattr(self, "_ramp_table_cache", None)
        if cached is not None and cached[0] is self._ramps:
            return cached[1]
        table = np.array(self._ramps, dtype=np.float64)
        self._ramp_table_cache = (self._ramps, table)
        return table

    def _derivs(self, x: FloatArray | float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """y, y', y'' at ``x``: both transitions as one (2, n) evaluation of the smoothstep
        (the controller calls this every step on its horizon's points)."""
        xs = _as_array(x)
        if kernels.enabled():
            y, dy, ddy = ramp_kernel.ramp_derivs(xs.reshape(-1), self._ramp_table())
            return y.reshape(xs.shape), dy.reshape(xs.shape), ddy.reshape(xs.shape)
        xa, inv_len, w = self._ramp_arrays()
        s = np.clip((xs.reshape(1, -1) - xa) * inv_len, 0.0, 1.0)  # (2, n)
        s2 = s * s
        t = 1.0 - s
        p = s2 * s * (10.0 + s * (6.0 * s - 15.0))
        dp = 30.0 * s2 * (t * t)
        ddp = 60.0 * s * t * (1.0 - 2.0 * s)
        y = (w[0] @ p + self._ramps[0][2]).reshape(xs.shape)
        return y, (w[1] @ dp).reshape(xs.shape), (w[2] @ ddp).reshape(xs.shape)

    def y(self, x: FloatArray | float) -> FloatArray:
        """Reference lateral position y_ref(x), m."""
        return self._derivs(x)[0]

    def heading(self, x: FloatArray | float) -> FloatArray:
        """Reference heading atan(dy/dx), rad."""
        return np.arctan(self._derivs(x)[1])

    def curvature(self, x: FloatArray | float) -> FloatArray:
        """Signed curvature y'' / (1 + y'^2)^1.5, 1/m."""
        _, dy, ddy = self._derivs(x)
        out: FloatArray = ddy / (1.0 + dy * dy) ** 1.5
        return out

    def reference(self, x: FloatArray | float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(y, heading, curvature) at ``x`` in one evaluation (the controller's lookup).

        Element for element the same numbers as :meth:`y`, :meth:`heading`, :meth:`curvature`.
        """
        if kernels.enabled():
            xs = _as_array(x)
            if xs.ndim == 1:  # the controller's horizon: no reshapes
                return ramp_kernel.ramp_reference(xs, self._ramp_table())
            y, heading, curv = ramp_kernel.ramp_reference(xs.reshape(-1), self._ramp_table())
            return y.reshape(xs.shape), heading.reshape(xs.shape), curv.reshape(xs.shape)
        y, dy, ddy = self._derivs(x)
        curv = ddy / (1.0 + dy * dy) ** 1.5
        return y, np.arctan(dy), curv


# Uniform quintic B-spline: on knot interval i, y(t) = [1 t .. t^5] @ _BSPLINE5 @ c[i:i+6] / 120.
_BSPLINE5 = (
    np.array(
        [
            [1, 26, 66, 26, 1, 0],
            [-5, -50, 0, 50, 5, 0],
            [10, 20, -60, 20, 10, 0],
            [-10, 20, 0, -20, 10, 0],
            [5, -20, 30, -20, 5, 0],
            [-1, 5, -10, 10, -5, 1],
        ],
        dtype=np.float64,
    )
    / 120.0
)


def _monomials(t: FloatArray, nu: int) -> FloatArray:
    """Rows d^nu/dt^nu [1, t, ..., t^5] for each t."""
    out = np.zeros((t.size, 6))
    for p in range(nu, 6):
        out[:, p] = math.perm(p, nu) * t ** (p - nu)
    return out


@dataclass(frozen=True)
class UniformQuinticSpline:
    """y(x) = sum_j c_j B_j(x), uniform knots x0 + i h (i = 0..n), constant outside [x0, x1].

    ``coef`` has n + 5 entries; the first five are 0 and the last five equal, so the spline
    joins y = 0 before x0 and y = coef[-1] after x1 with four continuous derivatives.
    """

    x0: float
    h: float
    coef: FloatArray

    @property
    def n(self) -> int:
        return int(self.coef.size) - 5

    @property
    def x1(self) -> float:
        return self.x0 + self.n * self.h

    def _locate(self, x: FloatArray) -> tuple[FloatArray, npt.NDArray[np.intp]]:
        u = (np.clip(x, self.x0, self.x1) - self.x0) / self.h
        i = np.clip(np.floor(u).astype(np.intp), 0, self.n - 1)
        return u - i, i

    def rows(self, x: FloatArray, nu: int) -> FloatArray:
        """Dense (len(x), 6) weights of coef[i:i+6] giving d^nu y/dx^nu at x (inside)."""
        t, _ = self._locate(x)
        out: FloatArray = _monomials(t, nu) @ _BSPLINE5 / self.h**nu
        return out

    def design(self, x: FloatArray, nu: int) -> sparse.csr_matrix:
        """Sparse (len(x), n + 5) matrix A with A @ coef = d^nu y/dx^nu at x in [x0, x1]."""
        _, i = self._locate(x)
        cols = i[:, None] + np.arange(6)
        rows = np.repeat(np.arange(x.size), 6)
        return sparse.csr_matrix(
            (self.rows(x, nu).ravel(), (rows, cols.ravel())), shape=(x.size, self.coef.size)
        )

    def eval(self, x: FloatArray, nu: int = 0) -> FloatArray:
        """d^nu y/dx^nu at x (any shape), clamped to the constant extension outside."""
        flat = x.reshape(-1)
        _, i = self._locate(flat)
        block = self.coef[i[:, None] + np.arange(6)]
        val = np.sum(self.rows(flat, nu) * block, axis=1)
        if nu > 0:
            val = np.where((flat < self.x0) | (flat > self.x1), 0.0, val)
        out: FloatArray = val.reshape(x.shape)
        return out


@dataclass(frozen=True)
class _Fit:
    spline: UniformQuinticSpline
    min_ratio: float
    ratio: float


_GUARD_M = 1e-3  # gate guard band for the sampled gate constraints, m
_HEADROOM = 0.995  # a feasible path asks for at most this share of the limits
_W_CLOSE = 1e-3  # weight of the closeness term, 1/m^3 (scaled)
_W_TV = 1.0  # weight of the curvature variation term


def _grid(a: float, b: float, step: float) -> FloatArray:
    n = max(1, math.ceil((b - a) / step - 1e-9))
    return np.linspace(a, b, n + 1)


def _solve(
    c: FloatArray,
    a_ub: sparse.csr_matrix,
    b_ub: FloatArray,
    a_eq: sparse.csr_matrix,
    bounds: list[tuple[float | None, float | None]],
    what: str,
) -> FloatArray:
    from scipy.optimize import linprog

    message = ""
    for method in ("highs-ds", "highs-ipm"):  # dual simplex; interior point if it stalls
        res = linprog(
            c,
            A_ub=a_ub,
            b_ub=b_ub,
            A_eq=a_eq,
            b_eq=np.zeros(a_eq.shape[0]),
            bounds=bounds,
            method=method,
        )
        if res.status == 0:
            out: FloatArray = np.asarray(res.x, dtype=np.float64)
            return out
        message = f"{message}; {method}: {res.message}" if message else f"{method}: {res.message}"
    raise SolverError(f"followable DLC path: {what} LP failed ({message})")


def fit_gated_path(
    *,
    x0: float,
    x1: float,
    knot: float,
    gates: tuple[Gate, ...],
    target: Callable[[FloatArray], FloatArray],
    curvature_max: float,
    curvature_rate_max: float | None,
) -> _Fit:
    """The two LPs of :class:`Iso3888Followable` (see there); returns the spline and ratios."""
    n = max(2, math.ceil((x1 - x0) / knot - 1e-9))
    base = UniformQuinticSpline(x0, (x1 - x0) / n, np.zeros(n + 5))
    m = n + 5
    xc = _grid(x0, x1, base.h / 10)
    shape_rows = [base.design(xc, 2) / curvature_max]  # |.| <= ratio
    if curvature_rate_max is not None:
        shape_rows.append(base.design(xc, 3) / curvature_rate_max)
    shape = sparse.vstack(shape_rows, format="csr")
    xg = np.concatenate([_grid(gt.x0, gt.x1, 0.25) for gt in gates])
    lo = np.concatenate([np.full(_grid(gt.x0, gt.x1, 0.25).size, gt.lo) for gt in gates])
    hi = np.concatenate([np.full(_grid(gt.x0, gt.x1, 0.25).size, gt.hi) for gt in gates])
    g0 = base.design(xg, 0)
    gate_a = sparse.vstack([g0, -g0], format="csr")
    gate_b = np.concatenate([hi - _GUARD_M, -(lo + _GUARD_M)])
    eq = sparse.lil_matrix((4, m))
    for r in range(4):  # the last five coefficients are equal: y constant after x1
        eq[r, n] = -1.0
        eq[r, n + 1 + r] = 1.0
    fixed: list[tuple[float | None, float | None]] = [(0.0, 0.0)] * 5 + [(None, None)] * n

    # 1: least demand ratio s*
    k = shape.shape[0]
    ones = sparse.csr_matrix(np.ones((k, 1)))
    a1 = sparse.vstack(
        [
            sparse.hstack([shape, -ones]),
            sparse.hstack([-shape, -ones]),
            sparse.hstack([gate_a, sparse.csr_matrix((gate_a.shape[0], 1))]),
        ],
        format="csr",
    )
    b1 = np.concatenate([np.zeros(2 * k), gate_b])
    eq1 = sparse.hstack([eq, sparse.csr_matrix((4, 1))], format="csr")
    z = _solve(np.r_[np.zeros(m), 1.0], a1, b1, eq1, [*fixed, (0.0, None)], "least-demand")
    min_ratio = float(z[-1])
    ratio = max(_HEADROOM, 1.01 * min_ratio)

    # 2: least total curvature variation (plus a little closeness to the target) at that ratio
    xt = _grid(x0, x1, 0.25)
    dx = float(xt[1] - xt[0])
    t0, t3 = base.design(xt, 0), base.design(xt, 3)
    ne = xt.size
    eye = sparse.identity(ne, format="csr")
    nil = sparse.csr_matrix((ne, ne))
    zk = sparse.csr_matrix((2 * k + gate_a.shape[0], 2 * ne))
    a2 = sparse.vstack(
        [
            sparse.hstack([sparse.vstack([shape, -shape, gate_a]), zk]),
            sparse.hstack([t0, -eye, nil]),
            sparse.hstack([-t0, -eye, nil]),
            sparse.hstack([t3, nil, -eye]),
            sparse.hstack([-t3, nil, -eye]),
        ],
        format="csr",
    )
    yt = target(xt)
    b2 = np.concatenate([np.full(2 * k, ratio), gate_b, yt, -yt, np.zeros(2 * ne)])
    eq2 = sparse.hstack([eq, sparse.csr_matrix((4, 2 * ne))], format="csr")
    cost = np.r_[np.zeros(m), np.full(ne, _W_CLOSE * dx), np.full(ne, _W_TV * dx)]
    z = _solve(cost, a2, b2, eq2, [*fixed, *[(0.0, None)] * (2 * ne)], "smoothest")
    coef = z[:m].copy()
    coef[:5] = 0.0
    coef[n:] = coef[n]
    return _Fit(UniformQuinticSpline(x0, base.h, coef), min_ratio, ratio)


@functools.lru_cache(maxsize=32)
def _followable_fit(
    width: float,
    span_in: float,
    span_out: float,
    curvature_max: float,
    curvature_rate_max: float | None,
    knot: float,
) -> _Fit:
    """Cached :func:`fit_gated_path` for the DLC (sweeps rebuild the same track often)."""
    centre = Iso3888Centreline(width, span_in, span_out)
    fit = fit_gated_path(
        x0=-span_in,
        x1=DLC_BOUNDARIES[5] + span_out,
        knot=knot,
        gates=centre.layout.gates(),
        target=centre.y,
        curvature_max=curvature_max,
        curvature_rate_max=curvature_rate_max,
    )
    fit.spline.coef.setflags(write=False)
    return fit


class Iso3888Followable:
    """A path through the ISO 3888-2 gates that a car can follow at ``speed_mps``.

    The path is a uniform quintic B-spline (knots every ``knot_m``; C4, so heading, curvature
    and curvature rate are continuous), y = 0 before x = -min(lead_in, 40) and constant after
    x = 61 + min(run_out, 40).  Its coefficients come from two linear programs (HiGHS) using
    the small-slope bounds |curvature| <= |y''| and |d curvature/dx| ~ |y'''|:

    1. the least demand ratio s* = min max(v^2 |y''| / a_max, |y'''| / j_max) over paths that
       keep the vehicle centre inside every gate (|y - lane centre| <= lane width/2 - w/2, with
       a 1 mm guard band), where a_max = margin mu g and j_max = steer_rate_max /
       (wheelbase v) is the curvature rate per metre that a kinematic front-wheel-angle rate
       limit allows (``steer_rate_max=None`` drops that term);
    2. among the paths with ratio s = max(0.995, 1.01 s*), the one with the least total
       curvature variation (integral of |y'''|, i.e. the least steering travel; curvature
       comes out trapezoidal, clothoid-like), plus 1e-3 x the integral of |y - y_centreline|
       to settle the free levels on the straights.

    s* <= 0.985 means a path within 99.5 % of both limits exists and this is it.  Otherwise
    no path through the gates is feasible at this speed: the gates are kept, the path asks
    for 1.01 s* times the limits, and :attr:`feasible` is False.  For w = 1.8, mu 0.85,
    margin 0.8: s* = 1.54 at 80 km/h (10.4 m/s^2), 3.43 at 120 km/h (23.1 m/s^2); without the
    rate term the lateral-acceleration bound alone is 10.0 m/s^2 at 80 km/h (feasible up to
    65 km/h).  See docs/track-and-delay.md.
    """

    def __init__(
        self,
        vehicle_width: float = 1.8,
        lead_in: float = 100.0,
        run_out: float = 60.0,
        speed_mps: float = 80.0 / 3.6,
        mu: float = 0.85,
        margin: float = 0.8,
        g: float = 9.81,
        *,
        steer_rate_max: float | None = 0.296,
        wheelbase: float = 2.578,
        knot_m: float = 1.0,
    ) -> None:
        _check_lengths(lead_in, run_out)
        for label, val in (
            ("speed_mps", speed_mps),
            ("mu", mu),
            ("margin", margin),
            ("g", g),
            ("wheelbase", wheelbase),
            ("knot_m", knot_m),
        ):
            if not (math.isfinite(val) and val > 0):
                raise ConfigError(f"{label}: expected a number > 0, got {val}")
        if steer_rate_max is not None and not (
            math.isfinite(steer_rate_max) and steer_rate_max > 0
        ):
            raise ConfigError(f"steer_rate_max: expected a rate > 0 rad/s, got {steer_rate_max}")
        self.layout = Iso3888Layout(vehicle_width)
        self.name = "iso3888-followable"
        self.x_start = -float(lead_in)
        self.x_end = DLC_BOUNDARIES[5] + float(run_out)
        self.sections = _dlc_sections(self.x_start, self.x_end)
        self.speed_mps = float(speed_mps)
        self.accel_limit = margin * mu * g
        """The lateral-acceleration limit margin mu g, m/s^2."""
        self.curvature_rate_limit = (
            None if steer_rate_max is None else steer_rate_max / (wheelbase * self.speed_mps)
        )
        """j_max: the limit on |d curvature / dx|, 1/m^2 (None: not constrained)."""
        fit = _followable_fit(
            float(vehicle_width),
            min(float(lead_in), 40.0),
            min(float(run_out), 40.0),
            self.accel_limit / self.speed_mps**2,
            self.curvature_rate_limit,
            float(knot_m),
        )
        self.spline: UniformQuinticSpline = fit.spline
        self.min_demand_ratio = fit.min_ratio
        """s*: the least demand ratio of any path through the gates (<= 1: feasible)."""
        self.demand_ratio = fit.ratio
        """The demand ratio the path was built with."""
        self.wheelbase = float(wheelbase)
        self.feasible = self.peak_lateral_accel(self.speed_mps) <= self.accel_limit
        """True when the peak lateral acceleration at ``speed_mps`` is <= margin mu g."""

    def y(self, x: FloatArray | float) -> FloatArray:
        """Reference lateral position y_ref(x), m."""
        return self.spline.eval(_as_array(x), 0)

    def heading(self, x: FloatArray | float) -> FloatArray:
        """Reference heading atan(dy/dx), rad."""
        return np.arctan(self.spline.eval(_as_array(x), 1))

    def curvature(self, x: FloatArray | float) -> FloatArray:
        """Signed curvature y'' / (1 + y'^2)^1.5, 1/m."""
        xs = _as_array(x)
        dy = self.spline.eval(xs, 1)
        out: FloatArray = self.spline.eval(xs, 2) / (1.0 + dy * dy) ** 1.5
        return out

    def reference(self, x: FloatArray | float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(y, heading, curvature) at ``x`` with one evaluation per derivative (the controller's
        lookup); element for element the same numbers as the three methods."""
        xs = _as_array(x)
        dy = self.spline.eval(xs, 1)
        curv: FloatArray = self.spline.eval(xs, 2) / (1.0 + dy * dy) ** 1.5
        return self.spline.eval(xs, 0), np.arctan(dy), curv

    def curvature_rate(self, x: FloatArray | float) -> FloatArray:
        """d curvature / dx = y''' / (1 + y'^2)^1.5 - 3 y' y''^2 / (1 + y'^2)^2.5, 1/m^2."""
        xs = _as_array(x)
        d1, d2, d3 = (self.spline.eval(xs, nu) for nu in (1, 2, 3))
        q = 1.0 + d1 * d1
        out: FloatArray = d3 / q**1.5 - 3.0 * d1 * d2 * d2 / q**2.5
        return out

    def _grid(self) -> FloatArray:
        return np.arange(self.spline.x0, self.spline.x1 + 0.005, 0.01)

    def peak_curvature(self) -> float:
        """max |curvature| over the curved part of the path (1 cm grid), 1/m."""
        return float(np.max(np.abs(self.curvature(self._grid()))))

    def peak_lateral_accel(self, speed: float) -> float:
        """v^2 max|curvature| at ``speed`` (m/s): the lateral acceleration the path asks, m/s^2."""
        return speed * speed * self.peak_curvature()

    def peak_steer_rate(self, speed: float) -> float:
        """Kinematic front-wheel-angle rate wheelbase v max|d curvature/dx| at ``speed``, rad/s."""
        return self.wheelbase * speed * float(np.max(np.abs(self.curvature_rate(self._grid()))))
