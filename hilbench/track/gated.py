"""A smooth path through gates: a uniform quintic B-spline fitted by two linear programs.

:func:`fit_gated_path` finds the least demanding path (curvature and curvature rate against
their limits) that keeps the vehicle centre inside every :class:`Gate`, then the smoothest one
at that demand; :class:`~hilbench.track.iso3888.Iso3888Followable` uses it for the ISO 3888-2
gates (the method: docs/track-and-delay.md).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from hilbench.errors import SolverError
from hilbench.track.base import FloatArray

if TYPE_CHECKING:  # scipy is imported by the fit only: a node that evaluates a path needs none
    from scipy import sparse

__all__ = ["Gate", "GatedFit", "UniformQuinticSpline", "fit_gated_path", "lane_gates"]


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


def lane_gates(
    boundaries: tuple[float, ...],
    widths: tuple[float, float, float],
    centres: tuple[float, float, float],
    vehicle_width: float,
) -> tuple[Gate, Gate, Gate]:
    """Lanes 1, 3, 5 (between boundaries 0-1, 2-3, 4-5) as bounds on the vehicle centre:
    half = lane width / 2 - vehicle width / 2."""
    b = boundaries
    half = [(wi - vehicle_width) / 2 for wi in widths]
    return (
        Gate("1", b[0], b[1], centres[0], half[0]),
        Gate("3", b[2], b[3], centres[1], half[1]),
        Gate("5", b[4], b[5], centres[2], half[2]),
    )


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
        return self._weights(t, nu)

    def _weights(self, t: FloatArray, nu: int) -> FloatArray:
        """:meth:`rows` at the offsets ``t`` within each point's knot interval."""
        out: FloatArray = _monomials(t, nu) @ _BSPLINE5 / self.h**nu
        return out

    def design(self, x: FloatArray, nu: int) -> sparse.csr_matrix:
        """Sparse (len(x), n + 5) matrix A with A @ coef = d^nu y/dx^nu at x in [x0, x1]."""
        from scipy import sparse

        _, i = self._locate(x)
        cols = i[:, None] + np.arange(6)
        rows = np.repeat(np.arange(x.size), 6)
        return sparse.csr_matrix(
            (self.rows(x, nu).ravel(), (rows, cols.ravel())), shape=(x.size, self.coef.size)
        )

    def eval(self, x: FloatArray, nu: int = 0) -> FloatArray:
        """d^nu y/dx^nu at x (any shape), clamped to the constant extension outside."""
        return self.eval_many(x, (nu,))[0]

    def eval_many(self, x: FloatArray, nus: tuple[int, ...]) -> list[FloatArray]:
        """:meth:`eval` for each order in ``nus``, the knot interval found once (the same
        numbers: each order is the same expression on the same interval and block)."""
        flat = x.reshape(-1)
        t, i = self._locate(flat)
        block = self.coef[i[:, None] + np.arange(6)]
        outside = None
        out: list[FloatArray] = []
        for nu in nus:
            val = np.sum(self._weights(t, nu) * block, axis=1)
            if nu > 0:
                if outside is None:
                    outside = (flat < self.x0) | (flat > self.x1)
                val = np.where(outside, 0.0, val)
            out.append(val.reshape(x.shape))
        return out


@dataclass(frozen=True)
class GatedFit:
    """The fitted path and its demand ratios (least possible, and the one the path asks)."""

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
) -> GatedFit:
    """The two LPs of :class:`Iso3888Followable` (see there); returns the spline and ratios."""
    from scipy import sparse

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
    return GatedFit(UniformQuinticSpline(x0, base.h, coef), min_ratio, ratio)
