"""The condensed QP's layout for one problem shape, and the rows of Eq. 18 at each step.

Everything that depends only on (Np, Nc, number of input models, hard limits on/off) is built
once (:class:`QpShape`); a step fills in the constraint rows that depend on the prediction
(:func:`constraint_rows`).  See docs/modelling.md (Eq. 17-18).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hilbench.control.model import IDX_PSI, IDX_R, IDX_VY, IDX_Y
from hilbench.control.prediction import StackedPrediction, stacked_index

__all__ = ["QpShape", "build_shape", "constraint_rows"]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]


@dataclass(frozen=True, slots=True)
class QpShape:
    """Constant arrays of one problem shape (Np, Nc, models M, hard limits on/off).

    Rows of the constraint matrix: du bounds (Nc), u bounds (Nc), slack bounds (2), then L
    limits (the soft a_y of model 0; with hard limits beta, alpha_f, alpha_r of each model),
    each as K rows ``cz du - slack <= bound - c0`` and K rows ``cz du + slack >= -bound - c0``
    at the K constraint points.
    """

    np_: int
    nc: int
    n_soft: int  # 2 K
    n_hard: int  # 2 K (L - 1)
    a: FloatArray  # constant entries of the constraint matrix (read-only)
    lo: FloatArray  # constant entries of the lower bounds (read-only)
    hi: FloatArray  # constant entries of the upper bounds (read-only)
    bounds: FloatArray  # (L, 1) limit of each limit row block
    bounds_flat: FloatArray  # (L,) the same, flat (the compiled step's layout)
    neg_bounds: FloatArray  # (L, 1) its negation
    rows_x: IntArray  # (K,) rows of xs at the constraint points (j = pts + 1)
    rows_u: IntArray  # (K,) rows of us: the input applied after x(j)
    ix_cost: IntArray  # (Np, 2, 1+Nc) StackedPrediction.take: psi, Y of model 0, j = 1..Np
    ix_r: IntArray  # (K, M (1+Nc)) StackedPrediction.take: r at the constraint points
    ix_vy: IntArray  # (K, M (1+Nc)) the same for vy
    steps: FloatArray  # (Np,) 1, 2, ..., Np
    qw: FloatArray  # (2 Np,) output weights q_yaw, q_y, q_yaw, ...
    r_eye: FloatArray  # (Nc, Nc) r_du * I


def build_shape(
    np_: int,
    nc: int,
    models: int,
    pts: IntArray,
    steps: FloatArray,
    *,
    hard: bool,
    du_max: float,
    slack_max: float,
    limits: tuple[float, float, float],
    q: tuple[float, float],
    r_du: float,
) -> QpShape:
    """The constants of one problem shape: ``pts`` the constraint points (0-based steps),
    ``steps`` 1..Np, ``limits`` (a_y soft, beta, alpha), ``q`` (q_yaw, q_y) (read-only arrays)."""
    ay_max, beta_max, alpha_max = limits
    k = pts.size
    n_lim = 1 + (3 * models if hard else 0)
    base = 2 * nc + 2
    rows = base + 2 * k * n_lim
    a = np.zeros((rows, nc + 2))
    a[:nc, :nc] = np.eye(nc)
    a[nc : 2 * nc, :nc] = np.tril(np.ones((nc, nc)))
    a[2 * nc, nc] = a[2 * nc + 1, nc + 1] = 1.0
    lo = np.empty(rows)
    hi = np.empty(rows)
    lo[:nc] = -du_max
    hi[:nc] = du_max
    lo[2 * nc : base] = 0.0
    hi[2 * nc] = slack_max
    hi[2 * nc + 1] = np.inf
    for r in range(base, rows, 2 * k):
        cols = slice(nc, nc + 2) if r == base else slice(nc + 1, nc + 2)
        a[r : r + k, cols] = -1.0  # a_y: eps and eps_h; state limits: eps_h
        a[r + k : r + 2 * k, cols] = 1.0
        lo[r : r + k] = -np.inf
        hi[r + k : r + 2 * k] = np.inf
    per_model = [beta_max, alpha_max, alpha_max]
    bounds = np.array([ay_max, *(per_model * (models if hard else 0))])[:, None]
    qw = np.tile([q[0], q[1]], np_)
    arrays = [a, lo, hi, bounds, qw]
    rows_x = tuple(int(j) for j in pts + 1)
    sh = QpShape(
        np_=np_,
        nc=nc,
        n_soft=2 * k,
        n_hard=2 * k * (n_lim - 1),
        a=a,
        lo=lo,
        hi=hi,
        bounds=bounds,
        bounds_flat=np.ascontiguousarray(bounds[:, 0]),
        neg_bounds=-bounds,
        rows_x=np.asarray(pts + 1, dtype=np.intp),
        ix_cost=stacked_index(np_, nc, models, tuple(range(1, np_ + 1)), (IDX_PSI, IDX_Y), 1),
        ix_r=stacked_index(np_, nc, models, rows_x, (IDX_R,))[:, 0],
        ix_vy=stacked_index(np_, nc, models, rows_x, (IDX_VY,))[:, 0],
        rows_u=np.asarray(np.minimum(pts + 1, np_ - 1), dtype=np.intp),
        steps=steps,
        qw=qw,
        r_eye=r_du * np.eye(nc),
    )
    for arr in (*arrays, sh.neg_bounds, sh.rows_x, sh.rows_u, sh.r_eye):
        arr.setflags(write=False)
    return sh


def constraint_rows(
    sp: StackedPrediction,
    sh: QpShape,
    vx: float,
    last: float,
    u_max: float,
    lf: float,
    lr: float,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Rows of Eq. 18 (order in :class:`QpShape`): the step's own copies of A, lo and hi.

    Soft lateral acceleration a_y ~ vx r (steady-state kinematics) of the nominal model;
    state limits beta = vy / vx, alpha_f = u_bar - (vy + lf r) / vx, alpha_r = (lr r - vy)
    / vx of every model, each evaluated for the constant part and the Nc gradient
    columns of all models in one array operation.
    """
    nc = sh.nc
    width = 1 + nc
    bounds = sh.bounds
    n_lim = bounds.shape[0]
    k = sh.rows_x.size
    r_blk = sp.take(sh.ix_r)  # (K, M (1+Nc))
    lim = np.empty((n_lim, k, width))
    np.multiply(r_blk[:, :width], vx, out=lim[0])
    if n_lim > 1:
        nm = sp.models
        vy_blk = sp.take(sh.ix_vy)
        ub_blk = sp.us[sh.rows_u]
        per = lim[1:].reshape(nm, 3, k, width)
        shp = (k, nm, width)
        per[:, 0] = (vy_blk / vx).reshape(shp).transpose(1, 0, 2)
        per[:, 1] = (ub_blk - (vy_blk + lf * r_blk) / vx).reshape(shp).transpose(1, 0, 2)
        per[:, 2] = ((lr * r_blk - vy_blk) / vx).reshape(shp).transpose(1, 0, 2)
    base = 2 * nc + 2
    a = sh.a.copy()
    lo = sh.lo.copy()
    hi = sh.hi.copy()
    lo[nc : 2 * nc] = -u_max - last
    hi[nc : 2 * nc] = u_max - last
    a[base:].reshape(n_lim, 2, k, nc + 2)[:, :, :, :nc] = lim[:, None, :, 1:]
    c0 = lim[:, :, 0]
    hi[base:].reshape(n_lim, 2, k)[:, 0] = bounds - c0
    lo[base:].reshape(n_lim, 2, k)[:, 1] = sh.neg_bounds - c0
    return a, lo, hi
