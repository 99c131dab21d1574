"""One predictive controller, four strategies: MPC, AMPC, UM-AMPC and a delay predictor.

All four solve the condensed QP of Eq. 17-18 with OSQP:

    min  sum_{j=1}^{Np} |y(j) - y_ref(j)|_Q^2 + sum_{i<Nc} R du_i^2 + rho eps^2
    s.t. du_min <= du_i <= du_max,  u_min <= u(i) <= u_max,  0 <= eps <= eps_max,
         |a_y(j)| <= a_y,max + eps                           (soft, slack eps)
         |beta(j)| <= beta_max, |alpha_f(j)| <= alpha_max   (hard; ``constraints``)

with outputs y = [psi, Y] and the prediction of ``hilbench.control.prediction``.  They differ in
the horizon (fixed, or Eq. 8 adaptive) and in the input model (delay-free; one fixed delay; the
uncertain model built from the observed delays).  See docs/modelling.md for the reconstruction.

Speed (docs/benchmarks.md): everything that depends only on the problem shape (Np, Nc, D,
number of input models) is built once and cached (``_Shape``); a step evaluates the same
floating-point operations in the same order as the straightforward formulation, so OSQP sees
bit-identical data, but with a few dozen numpy calls instead of a few hundred.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np
import numpy.typing as npt

from hilbench import kernels
from hilbench.control import step_kernel
from hilbench.control.base import ControlOutput
from hilbench.control.delay_estimator import DelayEstimator
from hilbench.control.horizon import adaptive_horizon, horizon_bounds
from hilbench.control.model import (
    IDX_PSI,
    IDX_R,
    IDX_VY,
    IDX_Y,
    NX,
    DiscreteModel,
    ModelParams,
    continuous_jacobian,
    delayed_input_gammas,
    discretise,
)
from hilbench.control.prediction import (
    InputModel,
    StackedPrediction,
    predict_stacked,
    stacked_index,
)
from hilbench.control.qp import DaqpQp, DenseQp, QpSolver
from hilbench.delay.types import DelayFeedback
from hilbench.scenario.model import ControllerConfig
from hilbench.track.base import Track
from hilbench.vehicle.state import VehicleState

__all__ = ["DelayModel", "PredictiveController", "Strategy"]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]
DelayModel = Literal["none", "fixed", "uncertain"]
G = 9.81


@dataclass(frozen=True, slots=True)
class Strategy:
    """What distinguishes the controllers: horizon rule, input model, hard constraints."""

    adaptive_horizon: bool
    delay_model: DelayModel
    hard_constraints: bool


class _Reference(Protocol):
    """Optional track method ``reference(x) -> (y, heading, curvature)``: the three lookups of
    ``Track`` in one evaluation (arrays of x's shape).  Used when the track has it."""

    def __call__(self, x: FloatArray, /) -> tuple[FloatArray, FloatArray, FloatArray]: ...


@dataclass(frozen=True, slots=True)
class _Refs:
    """Reference heading and y at x + vg Ts j, j = 1..n (n >= Np)."""

    heading: FloatArray
    y: FloatArray


@dataclass(frozen=True, slots=True)
class _Shape:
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
        self._fixed = cfg.horizons(ts)  # (Np, Nc) in periods of ts
        self._np_hi = horizon_bounds(cfg.horizon, ts)[1]  # longest adaptive horizon
        self.u_max = math.radians(cfg.u_max_deg)
        self.du_max = cfg.du_max_rad_per_s * ts
        self.ay_max = cfg.constraints.lateral_accel_soft_g * mu * G
        self.beta_max = math.radians(cfg.constraints.sideslip_max_deg)
        self.alpha_max = math.radians(cfg.constraints.tyre_slip_max_deg)
        self.estimator = DelayEstimator(ts, cfg.delay_estimator)
        self._qps: dict[tuple[int, int, int, int], QpSolver] = {}
        self._pts: dict[int, IntArray] = {}
        self._shapes: dict[tuple[int, int, int], _Shape] = {}
        self._step_counts: dict[int, FloatArray] = {}
        self._failures = 0
        self._relaxations = 0
        # the compiled step (hilbench.kernels); tests switch an instance to the reference
        self.use_kernel = kernels.enabled()
        self._mp = np.array([params.mass, params.iz, params.lf, params.lr, params.cf, params.cr])
        self._kind_code = {"none": 0, "fixed": 1, "uncertain": 2}[strategy.delay_model]
        # step_kernel.build_qp's scalars; vx and the last command are set each step
        self._scal = np.array(
            [
                *(cfg.q_yaw, cfg.q_y, cfg.r_du_at(ts), cfg.rho, cfg.hard_penalty),
                *(0.0, params.lf, params.lr, self.u_max, 0.0),
            ]
        )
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

    def _points(self, np_: int) -> IntArray:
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

    def _steps(self, n: int) -> FloatArray:
        """1.0, 2.0, ..., n (cached, read-only)."""
        steps = self._step_counts.get(n)
        if steps is None:
            steps = np.arange(1.0, n + 1.0)
            steps.setflags(write=False)
            self._step_counts[n] = steps
        return steps

    def _shape(self, np_: int, nc: int, models: int) -> _Shape:
        """The cached constants of one problem shape (see ``_Shape``)."""
        key = (np_, nc, models)
        sh = self._shapes.get(key)
        if sh is not None:
            return sh
        cfg = self.cfg
        pts = self._points(np_)
        k = pts.size
        hard = self.strategy.hard_constraints
        n_lim = 1 + (3 * models if hard else 0)
        base = 2 * nc + 2
        rows = base + 2 * k * n_lim
        a = np.zeros((rows, nc + 2))
        a[:nc, :nc] = np.eye(nc)
        a[nc : 2 * nc, :nc] = np.tril(np.ones((nc, nc)))
        a[2 * nc, nc] = a[2 * nc + 1, nc + 1] = 1.0
        lo = np.empty(rows)
        hi = np.empty(rows)
        lo[:nc] = -self.du_max
        hi[:nc] = self.du_max
        lo[2 * nc : base] = 0.0
        hi[2 * nc] = cfg.slack_max
        hi[2 * nc + 1] = np.inf
        for r in range(base, rows, 2 * k):
            cols = slice(nc, nc + 2) if r == base else slice(nc + 1, nc + 2)
            a[r : r + k, cols] = -1.0  # a_y: eps and eps_h; state limits: eps_h
            a[r + k : r + 2 * k, cols] = 1.0
            lo[r : r + k] = -np.inf
            hi[r + k : r + 2 * k] = np.inf
        per_model = [self.beta_max, self.alpha_max, self.alpha_max]
        bounds = np.array([self.ay_max, *(per_model * (models if hard else 0))])[:, None]
        qw = np.tile([cfg.q_yaw, cfg.q_y], np_)
        arrays = [a, lo, hi, bounds, qw]
        rows_x = tuple(int(j) for j in pts + 1)
        sh = _Shape(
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
            steps=self._steps(np_),
            qw=qw,
            r_eye=cfg.r_du_at(self.ts) * np.eye(nc),
        )
        for arr in (*arrays, sh.neg_bounds, sh.rows_x, sh.rows_u, sh.r_eye):
            arr.setflags(write=False)
        self._shapes[key] = sh
        return sh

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
            cfg = self.cfg
            qp = (
                DaqpQp(p_mask, a_mask, cfg.daqp)
                if cfg.solver == "daqp"
                else DenseQp(p_mask, a_mask, cfg.osqp)
            )
            self._qps[key] = qp
        return qp

    # -- the step ----------------------------------------------------------------------------
    def step(self, state: VehicleState, feedback: DelayFeedback) -> ControlOutput:
        t0 = time.perf_counter()
        est = self.estimator
        est.update(feedback)
        strategy = self.strategy
        bound = est.bound_steps() if strategy.delay_model == "uncertain" else 0
        tau_s = est.network_delay_bound_s()
        track = self.track
        # ground-frame speed along x: the references sit at x + vg Ts j (Eq. 10's Y_ref)
        vg = state.vx * math.cos(state.psi) - state.vy * math.sin(state.psi)
        reference = getattr(track, "reference", None)  # optional one-call lookup (_Reference)
        refs: _Refs | None = None
        if strategy.adaptive_horizon:
            if reference is None:
                curvature = float(track.curvature(state.x))
            else:  # x itself and the points of the longest horizon, in one evaluation
                n_max = self._np_hi
                xq = np.empty(n_max + 1)
                xq[0] = state.x
                xq[1:] = state.x + vg * self.ts * self._steps(n_max)
                y_all, heading_all, curv_all = reference(xq)
                refs = _Refs(heading=heading_all[1:], y=y_all[1:])
                curvature = float(curv_all[0])
            np_, nc = adaptive_horizon(
                self.cfg.horizon, vx=state.vx, curvature=curvature, tau_s=tau_s, ts=self.ts
            )
        else:
            np_, nc = self._fixed
        x = np.array([state.vy, state.vx, state.psi, state.r, state.y, state.x])
        past = self._past
        last = float(past[0])
        model: DiscreteModel | None = None
        if self.use_kernel:  # the model work in one compiled call (step_kernel.prepare)
            kind = self._kind_code
            ad, cd, gammas, weights = step_kernel.prepare(
                self._mp,
                x,
                last,
                self.ts,
                kind,
                est.median_age() if kind == 1 else 0,
                est._counts,
                est.observed,
                self.cfg.delay_estimator.floor_steps,
                bound,
                self.cfg.taylor_order,
                strategy.hard_constraints,
            )
        else:
            a, b, c = continuous_jacobian(self.params, x, last)
            model = discretise(a, b, c, self.ts)
            _, gammas, weights = self._input_models(model, bound)
            ad, cd = model.ad, model.cd
        delta, status, failed = self._solve(
            ad, cd, model, gammas, weights, x, np_, nc, state, vg, refs, reference
        )
        past[1:] = past[:-1].copy()
        past[0] = delta
        return ControlOutput(
            delta=delta,
            solve_s=time.perf_counter() - t0,
            status=status,
            failed=failed,
            np=np_,
            nc=nc,
            delay_bound_steps=int(weights.shape[1]) - 1,
            delay_estimate_s=tau_s,
        )

    def _input_models(
        self, model: DiscreteModel, bound: int
    ) -> tuple[InputModel, FloatArray, FloatArray]:
        """The nominal input model, and the stacked (M, D+1, NX) Gammas and (M, D+1) weights
        of all models the prediction uses: the nominal one, then (UM-AMPC with hard limits)
        the one-hot vertices at the smallest and largest age of positive weight."""
        kind = self.strategy.delay_model
        if kind == "none":
            nominal = InputModel(model.bd[None, :], np.ones(1))
        elif kind == "fixed":
            nominal = _one_hot(model, self.estimator.median_age())
        else:
            w = self.estimator.age_weights(bound)
            nominal = self._uncertain(model, w)
            if self.strategy.hard_constraints and bound != 0:
                nz = np.flatnonzero(w > 0)
                lo, hi = int(nz[0]), int(nz[-1])
                ages = [lo] if hi == lo else [lo, hi]
                gammas = np.zeros((1 + len(ages), bound + 1, NX))
                weights = np.zeros((1 + len(ages), bound + 1))
                gammas[0] = nominal.gammas
                weights[0] = nominal.weights
                for m, age in enumerate(ages, start=1):
                    gammas[m, age] = model.bd
                    weights[m, age] = 1.0
                return nominal, gammas, weights
        return nominal, nominal.gammas[None], nominal.weights[None]

    def _uncertain(self, model: DiscreteModel, w: FloatArray) -> InputModel:
        """Gamma_i for the age weights w (Eq. 13-14): older commands act first in the period.

        The command of age i acts for theta_i = w_i Ts, after the older ones and followed by
        the younger ones for ``rest_i``: Gamma_i = e^{A rest_i} Gamma(theta_i), both by their
        truncated Taylor series, evaluated for all ages of positive weight at once (a stack
        of 6 x 6 products per series term).
        """
        if w.max() > 1 - 1e-12:
            return _one_hot(model, int(w.argmax()), depth=w.size - 1)
        h = self.cfg.taylor_order
        ts = self.ts
        ages: list[int] = []
        thetas: list[float] = []
        rests: list[float] = []
        start = 0.0
        for i, wi in zip(range(w.size - 1, -1, -1), w.tolist()[::-1], strict=True):
            theta = wi * ts
            if theta > 0:
                ages.append(i)
                thetas.append(theta)
                rests.append(ts - start - theta)
            start += theta
        gam = np.zeros((w.size, NX))
        gam[ages] = delayed_input_gammas(model.a, model.b, thetas, rests, h)
        return InputModel(gam, w)

    def _solve(
        self,
        ad: FloatArray,
        cd: FloatArray,
        model: DiscreteModel | None,
        gammas: FloatArray,
        weights: FloatArray,
        x: FloatArray,
        np_: int,
        nc: int,
        state: VehicleState,
        vg: float,
        refs: _Refs | None,
        reference: _Reference | None,
    ) -> tuple[float, str, bool]:
        last = float(self._past[0])
        sh = self._shape(np_, nc, weights.shape[0])
        vx = max(state.vx, 1.0)
        # references at the predicted longitudinal positions (Eq. 10's Y_ref)
        if refs is not None:  # evaluated with the horizon (step)
            heading_r, y_r = refs.heading[:np_], refs.y[:np_]
        else:
            xr = state.x + vg * self.ts * sh.steps
            if reference is not None:
                y_r, heading_r, _ = reference(xr)
            else:
                heading_r, y_r = self.track.heading(xr), self.track.y(xr)
        if model is None:
            scal = self._scal.copy()
            scal[5], scal[9] = vx, last
            p, q, rows_a, lo, hi, sc = step_kernel.build_qp_copy(
                ad,
                cd,
                gammas,
                weights,
                x,
                self._past,
                np_,
                nc,
                np.ascontiguousarray(heading_r, dtype=np.float64),
                np.ascontiguousarray(y_r, dtype=np.float64),
                scal,
                sh.rows_x,
                sh.rows_u,
                sh.bounds_flat,
                sh.a,
                sh.lo,
                sh.hi,
            )
        else:
            p, q, rows_a, lo, hi, sc = self._build_reference(
                model, gammas, weights, x, np_, nc, sh, heading_r, y_r, vx, last
            )
        res = self._qp(np_, nc, sh.n_soft, sh.n_hard).solve(p, q, rows_a, lo, hi)
        if res.ok and res.x is not None:
            z = res.x * sc
            self._plan = z[:nc].copy()
            if sh.n_hard and z[nc + 1] > 1e-6:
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

    def _build_reference(
        self,
        model: DiscreteModel,
        gammas: FloatArray,
        weights: FloatArray,
        x: FloatArray,
        np_: int,
        nc: int,
        sh: _Shape,
        heading_r: FloatArray,
        y_r: FloatArray,
        vx: float,
        last: float,
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """The scaled QP of Eq. 17-18 with numpy (the readable reference)."""
        cfg = self.cfg
        sp = predict_stacked(model, gammas, weights, x, self._past, np_, nc)
        yref = np.column_stack([heading_r, y_r])
        cost = sp.take(sh.ix_cost)  # (Np, 2, 1+Nc): psi, Y of model 0 at j = 1..Np
        out0 = cost[:, :, 0]  # (Np, 2) its constant part (a view)
        theta = cost[:, :, 1:].reshape(2 * np_, nc)  # a C-ordered copy
        err = (out0 - yref).reshape(-1)
        qt = theta.T * sh.qw
        nz = nc + 2
        p = np.zeros((nz, nz))
        p[:nc, :nc] = 2 * (qt @ theta + sh.r_eye)
        p[nc, nc] = 2 * cfg.rho
        # eps_h: the state limits' slack, penalised hard_penalty times harder than eps
        p[nc + 1, nc + 1] = 2 * cfg.rho * cfg.hard_penalty
        q = np.zeros(nz)
        q[:nc] = 2 * (qt @ err)
        rows_a, lo, hi = self._constraints(sp, sh, vx, last)
        # Jacobi scaling (unit Hessian diagonal) and unit-norm constraint rows: OSQP's ADMM
        # needs far fewer iterations on this badly scaled problem (docs/modelling.md)
        sc = 1.0 / np.sqrt(np.maximum(p.diagonal(), 1e-12))
        p = p * (sc[:, None] * sc)  # np.outer(sc, sc)
        q = q * sc
        rows_a *= sc  # this step's own copy (_constraints)
        rown = 1.0 / np.maximum(np.abs(rows_a).max(axis=1), 1e-9)
        rows_a *= rown[:, None]
        lo *= rown
        hi *= rown
        return p, q, rows_a, lo, hi, sc

    def _clip(self, delta: float) -> float:
        return min(max(delta, -self.u_max), self.u_max)

    def _constraints(
        self, sp: StackedPrediction, sh: _Shape, vx: float, last: float
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Rows of Eq. 18 (order in ``_Shape``): the step's own copies of A, lo and hi.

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
            lf, lr = self.params.lf, self.params.lr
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
        lo[nc : 2 * nc] = -self.u_max - last
        hi[nc : 2 * nc] = self.u_max - last
        a[base:].reshape(n_lim, 2, k, nc + 2)[:, :, :, :nc] = lim[:, None, :, 1:]
        c0 = lim[:, :, 0]
        hi[base:].reshape(n_lim, 2, k)[:, 0] = bounds - c0
        lo[base:].reshape(n_lim, 2, k)[:, 1] = sh.neg_bounds - c0
        return a, lo, hi


def _one_hot(model: DiscreteModel, age: int, depth: int | None = None) -> InputModel:
    d = age if depth is None else depth
    g = np.zeros((d + 1, NX))
    g[age] = model.bd
    w = np.zeros(d + 1)
    w[age] = 1.0
    return InputModel(g, w)
