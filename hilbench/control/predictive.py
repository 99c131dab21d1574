"""One predictive controller, four strategies: MPC, AMPC, UM-AMPC and a delay predictor.

All four solve the condensed QP of Eq. 17-18 with OSQP:

    min  sum_{j=1}^{Np} |y(j) - y_ref(j)|_Q^2 + sum_{i<Nc} R du_i^2 + rho eps^2
    s.t. du_min <= du_i <= du_max,  u_min <= u(i) <= u_max,  0 <= eps <= eps_max,
         |a_y(j)| <= a_y,max + eps                           (soft, slack eps)
         |beta(j)| <= beta_max, |alpha_f(j)| <= alpha_max   (hard; ``constraints``)

with outputs y = [psi, Y] and the prediction of ``hilbench.control.prediction``.  They differ in
the horizon (fixed, or Eq. 8 adaptive) and in the input model (delay-free; one fixed delay; the
uncertain model built from the observed delays).  See docs/modelling.md for the reconstruction.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

from hilbench.control.base import ControlOutput
from hilbench.control.delay_estimator import DelayEstimator
from hilbench.control.horizon import adaptive_horizon
from hilbench.control.model import (
    IDX_PSI,
    IDX_R,
    IDX_VY,
    IDX_Y,
    NX,
    DiscreteModel,
    ModelParams,
    continuous_jacobian,
    discretise,
    input_gamma,
)
from hilbench.control.prediction import InputModel, Prediction, predict
from hilbench.control.qp import DaqpQp, DenseQp, QpSolver
from hilbench.delay.types import DelayFeedback
from hilbench.scenario.model import ControllerConfig
from hilbench.track.base import Track
from hilbench.vehicle.state import VehicleState

__all__ = ["DelayModel", "PredictiveController", "Strategy"]

FloatArray = npt.NDArray[np.float64]
DelayModel = Literal["none", "fixed", "uncertain"]
G = 9.81
_SOLVERS: dict[str, type[DenseQp] | type[DaqpQp]] = {"osqp": DenseQp, "daqp": DaqpQp}


@dataclass(frozen=True, slots=True)
class Strategy:
    """What distinguishes the controllers: horizon rule, input model, hard constraints."""

    adaptive_horizon: bool
    delay_model: DelayModel
    hard_constraints: bool


class PredictiveController:
    """Set up once; ``step`` once per period.  Never returns NaN (falls back, counts it)."""

    def __init__(
        self,
        name: str,
        cfg: ControllerConfig,
        strategy: Strategy,
        *,
        track: Track,
        params: ModelParams,
        ts: float,
        mu: float = 0.85,
    ) -> None:
        self.name = name
        self.cfg = cfg
        self.strategy = strategy
        self.track = track
        self.params = params
        self.ts = ts
        self.u_max = math.radians(cfg.u_max_deg)
        self.du_max = cfg.du_max_rad_per_s * ts
        self.ay_max = cfg.constraints.lateral_accel_soft_g * mu * G
        self.beta_max = math.radians(cfg.constraints.sideslip_max_deg)
        self.alpha_max = math.radians(cfg.constraints.tyre_slip_max_deg)
        self.estimator = DelayEstimator(ts, cfg.delay_estimator)
        self._qps: dict[tuple[int, int, int, int], QpSolver] = {}
        self._pts: dict[int, npt.NDArray[np.intp]] = {}
        self._static: dict[tuple[int, int, int], FloatArray] = {}
        self._failures = 0
        self._relaxations = 0
        self.reset()

    # -- bookkeeping -------------------------------------------------------------------------
    def reset(self) -> None:
        depth = self.cfg.delay_estimator.ceiling_steps + 2
        self._past = np.zeros(depth)  # u(-1), u(-2), ... (commands sent), rad
        self._plan: FloatArray | None = None
        self._failures = 0
        self._relaxations = 0
        self.estimator.reset()

    @property
    def failures(self) -> int:
        return self._failures

    @property
    def relaxations(self) -> int:
        """Steps whose hard state constraints had to be dropped to stay feasible."""
        return self._relaxations

    def _points(self, np_: int) -> npt.NDArray[np.intp]:
        """Prediction steps (0-based into j = 1..Np) where a_y and state limits are imposed.

        ``constraint_points`` of them: the first four steps, then evenly spread to Np (a
        limit between two points is not enforced; the linear model's states vary smoothly).
        """
        pts = self._pts.get(np_)
        if pts is None:
            n = self.cfg.constraint_points
            if n <= 0 or n >= np_:
                pts = np.arange(np_)
            else:
                head = min(4, n)
                tail = np.round(np.linspace(head, np_ - 1, n - head)).astype(np.intp)
                pts = np.unique(np.concatenate([np.arange(head), tail]))
            pts.setflags(write=False)
            self._pts[np_] = pts
        return pts

    def _qp(self, np_: int, nc: int, n_soft: int, n_hard: int) -> QpSolver:
        """The cached OSQP problem of one shape (z = [du_0..du_{Nc-1}, eps, eps_h])."""
        key = (np_, nc, n_soft, n_hard)
        qp = self._qps.get(key)
        if qp is None:
            nz = nc + 2
            p_mask = np.zeros((nz, nz), dtype=bool)
            p_mask[:nc, :nc] = True
            p_mask[nc, nc] = p_mask[nc + 1, nc + 1] = True
            base = 2 * nc + 2
            a_mask = np.zeros((base + n_soft + n_hard, nz), dtype=bool)
            a_mask[:nc, :nc] = np.eye(nc, dtype=bool)
            a_mask[nc : 2 * nc, :nc] = np.tril(np.ones((nc, nc), dtype=bool))
            a_mask[2 * nc, nc] = a_mask[2 * nc + 1, nc + 1] = True
            a_mask[base:, :nc] = True
            a_mask[base : base + n_soft, nc : nc + 2] = True
            a_mask[base + n_soft :, nc + 1] = True
            qp = _SOLVERS[self.cfg.solver](p_mask, a_mask, self.cfg.osqp)
            self._qps[key] = qp
        return qp

    # -- the step ----------------------------------------------------------------------------
    def step(self, state: VehicleState, feedback: DelayFeedback) -> ControlOutput:
        t0 = time.perf_counter()
        est = self.estimator
        est.update(feedback)
        bound = est.bound_steps() if self.strategy.delay_model == "uncertain" else 0
        tau_s = est.network_delay_bound_s()
        if self.strategy.adaptive_horizon:
            np_, nc = adaptive_horizon(
                self.cfg.horizon,
                vx=state.vx,
                curvature=float(self.track.curvature(state.x)),
                tau_s=tau_s,
            )
        else:
            np_, nc = self.cfg.np, self.cfg.nc
        x = np.array([state.vy, state.vx, state.psi, state.r, state.y, state.x])
        last = float(self._past[0])
        a, b, c = continuous_jacobian(self.params, x, last)
        model = discretise(a, b, c, self.ts)
        nominal, vertices = self._input_models(model, bound)
        delta, status, failed = self._solve(model, nominal, vertices, x, np_, nc, state)
        self._past[1:] = self._past[:-1].copy()
        self._past[0] = delta
        return ControlOutput(
            delta=delta,
            solve_s=time.perf_counter() - t0,
            status=status,
            failed=failed,
            np=np_,
            nc=nc,
            delay_bound_steps=nominal.depth,
            delay_estimate_s=tau_s,
        )

    def _input_models(
        self, model: DiscreteModel, bound: int
    ) -> tuple[InputModel, list[InputModel]]:
        kind = self.strategy.delay_model
        if kind == "none":
            return InputModel(model.bd[None, :], np.ones(1)), []
        if kind == "fixed":
            d = self.estimator.median_age()
            return _one_hot(model, d), []
        w = self.estimator.age_weights(bound)
        nominal = self._uncertain(model, w)
        if not self.strategy.hard_constraints or bound == 0:
            return nominal, []
        nz = np.flatnonzero(w > 0)
        lo, hi = int(nz[0]), int(nz[-1])
        verts = [_one_hot(model, lo, depth=bound)]
        if hi != lo:
            verts.append(_one_hot(model, hi, depth=bound))
        return nominal, verts

    def _uncertain(self, model: DiscreteModel, w: FloatArray) -> InputModel:
        """Gamma_i for the age weights w (Eq. 13-14): older commands act first in the period."""
        if np.max(w) > 1 - 1e-12:
            return _one_hot(model, int(np.argmax(w)), depth=w.size - 1)
        h = self.cfg.taylor_order
        ts = self.ts
        gam = np.zeros((w.size, NX))
        start = 0.0
        for i in range(w.size - 1, -1, -1):
            theta = w[i] * ts
            if theta > 0:
                rest = ts - start - theta
                gam[i] = _expm_taylor(model.a, rest, h + 1) @ input_gamma(
                    model.a, model.b, theta, h
                )
            start += theta
        return InputModel(gam, w)

    def _solve(
        self,
        model: DiscreteModel,
        nominal: InputModel,
        vertices: list[InputModel],
        x: FloatArray,
        np_: int,
        nc: int,
        state: VehicleState,
    ) -> tuple[float, str, bool]:
        past = self._past
        last = float(past[0])
        preds = predict(model, [nominal, *vertices], x, past, np_, nc)
        pred = preds[0]
        vx = max(state.vx, 1.0)
        # references at the predicted longitudinal positions (Eq. 10's Y_ref)
        vg = state.vx * math.cos(state.psi) - state.vy * math.sin(state.psi)
        xs = np.asarray(state.x + vg * self.ts * np.arange(1, np_ + 1), dtype=np.float64)
        yref = np.column_stack([self.track.heading(xs), self.track.y(xs)])
        out0 = pred.x0[1:, [IDX_PSI, IDX_Y]]  # (Np, 2)
        theta = pred.xz[1:, [IDX_PSI, IDX_Y], :].reshape(2 * np_, nc)
        qw = np.tile([self.cfg.q_yaw, self.cfg.q_y], np_)
        err = (out0 - yref).reshape(-1)
        qt = theta.T * qw
        nz = nc + 2
        p = np.zeros((nz, nz))
        p[:nc, :nc] = 2 * (qt @ theta + self.cfg.r_du * np.eye(nc))
        p[nc, nc] = 2 * self.cfg.rho
        # eps_h: the state limits' slack, penalised hard_penalty times harder than eps
        p[nc + 1, nc + 1] = 2 * self.cfg.rho * self.cfg.hard_penalty
        q = np.zeros(nz)
        q[:nc] = 2 * (qt @ err)
        rows_a, lo, hi = self._constraints(preds, np_, nc, vx, last)
        n_soft = 2 * self._points(np_).size
        n_hard = rows_a.shape[0] - (2 * nc + 2 + n_soft)
        # Jacobi scaling (unit Hessian diagonal) and unit-norm constraint rows: OSQP's ADMM
        # needs far fewer iterations on this badly scaled problem (docs/modelling.md)
        sc = 1.0 / np.sqrt(np.maximum(np.diag(p), 1e-12))
        p = p * np.outer(sc, sc)
        q = q * sc
        rows_a *= sc  # this step's own copy (_constraints)
        rown = 1.0 / np.maximum(np.max(np.abs(rows_a), axis=1), 1e-9)
        rows_a *= rown[:, None]
        res = self._qp(np_, nc, n_soft, n_hard).solve(p, q, rows_a, lo * rown, hi * rown)
        if res.ok and res.x is not None:
            z = res.x * sc
            self._plan = z[:nc].copy()
            if n_hard and z[nc + 1] > 1e-6:
                self._relaxations += 1  # the state limits could not all be met
            return self._clip(last + float(z[0])), res.status, False
        self._failures += 1
        if self._plan is not None and self._plan.size > 1:
            self._plan = np.append(self._plan[1:], 0.0)
            delta = last + float(self._plan[0])
        else:
            self._plan = None
            delta = last
        return self._clip(delta if math.isfinite(delta) else 0.0), res.status, True

    def _clip(self, delta: float) -> float:
        return min(max(delta, -self.u_max), self.u_max)

    def _constraints(
        self, preds: list[Prediction], np_: int, nc: int, vx: float, last: float
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Rows of Eq. 18: input bounds, slack bounds, soft a_y, state limits per model.

        Row order: du bounds (Nc), u bounds (Nc), slack bounds (2); then, for the soft a_y
        limit and for each state limit of each prediction, K rows ``cz du - slack <= bound -
        c0`` followed by K rows ``cz du + slack >= -bound - c0`` at the K constraint points.
        The constant entries come from a per-shape template; a step writes the rest.
        """
        pts = self._points(np_)
        k = pts.size
        n_lim = 3 * len(preds) if self.strategy.hard_constraints else 0
        base = 2 * nc + 2
        rows = base + 2 * k * (1 + n_lim)
        a = self._static_rows(nc, k, rows).copy()
        lo = np.empty(rows)
        hi = np.empty(rows)
        lo[:nc] = -self.du_max
        hi[:nc] = self.du_max
        lo[nc : 2 * nc] = -self.u_max - last
        hi[nc : 2 * nc] = self.u_max - last
        lo[2 * nc : base] = 0.0
        hi[2 * nc] = self.cfg.slack_max
        hi[2 * nc + 1] = np.inf
        pred = preds[0]
        # soft lateral acceleration a_y ~ vx r (steady-state kinematics): slack eps up to
        # slack_max, beyond that eps_h at the hard penalty, so the QP is always feasible
        limits = [(pred.x0[1:, IDX_R][pts] * vx, pred.xz[1:, IDX_R, :][pts] * vx, self.ay_max)]
        if n_lim:
            for pr in preds:
                limits += self._state_limits(pr, vx, pts)
        r = base
        for c0, cz, bound in limits:
            a[r : r + k, :nc] = cz
            a[r + k : r + 2 * k, :nc] = cz
            lo[r : r + k] = -np.inf
            hi[r : r + k] = bound - c0
            lo[r + k : r + 2 * k] = -bound - c0
            hi[r + k : r + 2 * k] = np.inf
            r += 2 * k
        return a, lo, hi

    def _static_rows(self, nc: int, k: int, rows: int) -> FloatArray:
        """The constant entries of the constraint rows of one shape (cached, read-only)."""
        key = (nc, k, rows)
        a = self._static.get(key)
        if a is None:
            base = 2 * nc + 2
            a = np.zeros((rows, nc + 2))
            a[:nc, :nc] = np.eye(nc)
            a[nc : 2 * nc, :nc] = np.tril(np.ones((nc, nc)))
            a[2 * nc, nc] = a[2 * nc + 1, nc + 1] = 1.0
            for r in range(base, rows, 2 * k):
                cols = slice(nc, nc + 2) if r == base else slice(nc + 1, nc + 2)
                a[r : r + k, cols] = -1.0  # a_y: eps and eps_h; state limits: eps_h
                a[r + k : r + 2 * k, cols] = 1.0
            a.setflags(write=False)
            self._static[key] = a
        return a

    def _state_limits(
        self, pr: Prediction, vx: float, pts: npt.NDArray[np.intp]
    ) -> list[tuple[FloatArray, FloatArray, float]]:
        """(constant, gradient, bound) of beta, alpha_f and alpha_r at j = 1..Np."""
        lf, lr = self.params.lf, self.params.lr
        vy0, vyz = pr.x0[1:, IDX_VY][pts], pr.xz[1:, IDX_VY, :][pts]
        r0, rz = pr.x0[1:, IDX_R][pts], pr.xz[1:, IDX_R, :][pts]
        # the input acting after x(j) is the applied input of period j
        ub0 = np.append(pr.u0[1:], pr.u0[-1])[pts]
        ubz = np.vstack([pr.uz[1:], pr.uz[-1:]])[pts]
        return [
            (vy0 / vx, vyz / vx, self.beta_max),
            (ub0 - (vy0 + lf * r0) / vx, ubz - (vyz + lf * rz) / vx, self.alpha_max),
            ((lr * r0 - vy0) / vx, (lr * rz - vyz) / vx, self.alpha_max),
        ]


def _one_hot(model: DiscreteModel, age: int, depth: int | None = None) -> InputModel:
    d = age if depth is None else depth
    g = np.zeros((d + 1, NX))
    g[age] = model.bd
    w = np.zeros(d + 1)
    w[age] = 1.0
    return InputModel(g, w)


def _expm_taylor(a: FloatArray, t: float, order: int) -> FloatArray:
    """e^{A t} by its Taylor series (the same truncation family as Eq. 14)."""
    out = np.eye(NX)
    if t <= 0:
        return out
    term = np.eye(NX)
    for n in range(1, order + 1):
        term = term @ a * (t / n)
        out = out + term
    return out
