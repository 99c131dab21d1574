"""The controller section: kind, horizons (fixed or Eq. 8), weights, constraints, solvers."""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import Field, model_validator

from hilbench.scenario.fields import Coeff, Frozen, NonNeg, Pos, Weight

__all__ = [
    "DEFAULT_NC_S",
    "DEFAULT_NP_S",
    "MAX_STEPS",
    "ConstraintConfig",
    "ControllerConfig",
    "ControllerGuardConfig",
    "DaqpConfig",
    "DelayEstimatorConfig",
    "HorizonConfig",
    "OsqpConfig",
    "adaptive_horizon",
    "eq8_periods",
    "horizon_bounds",
    "steps_of",
]


class HorizonConfig(Frozen):
    """Adaptive horizon of Eq. 8: Np = k1 Vx' + b1 + k2 C' + b2 + k3 tau' + b3 (Table 4).

    The primes are the normalisations the paper leaves open (see docs/modelling.md):
    Vx' = Vx / vx_ref_mps, C' = |curvature| / curvature_ref_per_m, tau' = tau / tau_ref_s.
    """

    k1: Coeff = 5.32
    b1: Coeff = 8.21
    k2: Coeff = 0.05
    b2: Coeff = 0.45
    k3: Coeff = 0.23
    b3: Coeff = 1.12
    vx_ref_mps: Annotated[float, Field(ge=0.1, le=1000)] = Field(
        default=120.0 / 3.6,
        description="Speed normalisation of Eq. 8 [m/s]; 0.1..1000 keeps k1 Vx' finite.",
    )
    curvature_ref_per_m: Annotated[float, Field(ge=1e-6, le=1e3)] = Field(
        default=1.0,
        description="Curvature normalisation of Eq. 8 [1/m]; 1e-6..1e3 keeps k2 C' finite.",
    )
    tau_ref_s: Annotated[float, Field(ge=1e-6, le=10)] = Field(
        default=0.001,
        description="Delay normalisation of Eq. 8 [s]; 1e-6..10 keeps k3 tau' finite.",
    )
    np_min: Annotated[int, Field(ge=2, le=200)] = 5
    np_max: Annotated[int, Field(ge=2, le=200)] = 80
    n: Annotated[int, Field(ge=1, le=50)] = 4
    scaling: Literal["paper", "time", "base"] = Field(
        default="base",
        description=(
            "paper: Eq. 8's Np in periods of the run's Ts, clipped to [np_min, np_max] (the "
            "paper's form). time: Eq. 8 gives periods of ts_ref_s (the Ts its coefficients were "
            "fitted at), i.e. a preview time Np ts_ref_s; the run uses that time in its own "
            "periods, clipped to [preview_min_s, preview_max_s]. base (default): as time, but "
            "Eq. 8's intercepts b1 + b2 + b3 are replaced by preview_base_s, so its speed, "
            "curvature and delay terms add preview on top of the fixed horizons' 0.8 s instead "
            "of being swallowed by the floor (docs/modelling.md)."
        ),
    )
    ts_ref_s: Annotated[float, Field(ge=0.001, le=0.2)] = Field(
        default=0.02, description="Ts Eq. 8's coefficients were fitted at (time scaling), s."
    )
    preview_min_s: Annotated[float, Field(gt=0, le=10)] = Field(
        default=0.8, description="Shortest preview Np Ts of the time scaling, s."
    )
    nc_max_s: Annotated[float, Field(gt=0, le=10)] | None = Field(
        default=0.2,
        description=(
            "Longest control horizon Nc Ts of the base scaling, s (null: Nc = Np / n alone). "
            "Moves planned beyond ~0.2 s exploit the linearised model's error at speed: at "
            "120 km/h, Np 1 s, Nc 0.24 s instead of 0.2 s took MPC from 3.7 to 21 cm under "
            "Gaussian delay (docs/modelling.md). time and paper keep Nc = Np / n."
        ),
    )
    preview_max_s: Annotated[float, Field(gt=0, le=10)] = Field(
        default=1.6, description="Longest preview Np Ts of the time scaling, s."
    )
    preview_base_s: Annotated[float, Field(gt=0, le=10)] = Field(
        default=0.8,
        description="Preview of the base scaling with every Eq. 8 term at 0 (Vx, C, tau), s.",
    )

    @model_validator(mode="after")
    def _range(self) -> HorizonConfig:
        if self.np_min > self.np_max:
            raise ValueError("np_min must not exceed np_max")
        if self.preview_min_s > self.preview_max_s:
            raise ValueError("preview_min_s must not exceed preview_max_s")
        return self


class DelayEstimatorConfig(Frozen):
    """Online delay estimate from SBW status timestamps (sliding window)."""

    window: Annotated[int, Field(ge=1, le=100000)] = 100
    quantile: Annotated[float, Field(gt=0, le=1)] = 0.99
    floor_steps: Annotated[int, Field(ge=0, le=100)] = 0
    ceiling_steps: Annotated[int, Field(ge=0, le=100)] = 6

    @model_validator(mode="after")
    def _range(self) -> DelayEstimatorConfig:
        if self.floor_steps > self.ceiling_steps:
            raise ValueError("floor_steps must not exceed ceiling_steps")
        return self


class ConstraintConfig(Frozen):
    """State limits of Eq. 18 (all controllers; "hard": penalised 1e4x harder than a_y)."""

    sideslip_max_deg: Pos = 12.0
    tyre_slip_max_deg: Pos = 2.5
    lateral_accel_soft_g: Pos = 0.9
    enabled: bool = True


class OsqpConfig(Frozen):
    """OSQP settings."""

    max_iter: Annotated[int, Field(ge=1, le=1000000)] = 4000
    eps_abs: Pos = 1e-4
    eps_rel: Pos = 1e-4
    polish: bool = False


class DaqpConfig(Frozen):
    """DAQP settings (the default QP solver)."""

    iter_limit: Annotated[int, Field(ge=1, le=1000000)] = 1000  # active-set iterations


DEFAULT_NP_S = 0.8
"""Default prediction horizon, s (docs/modelling.md: the shortest preview with margin that kept
every built-in controller within 5 cm on the followable path at 40-120 km/h, Ts 0.01-0.05 s)."""
DEFAULT_NC_S = 0.2
"""Default control horizon, s (Np / 4, the paper's 20 / 5)."""
MAX_STEPS = 200
"""Longest horizon in periods."""


def steps_of(seconds: float, ts: float) -> int:
    """round(seconds / ts) clipped to [1, MAX_STEPS] (1e-9 guards 0.8 / 0.02 = 39.99...)."""
    return min(MAX_STEPS, max(1, math.floor(seconds / ts + 0.5 + 1e-9)))


class ControllerGuardConfig(Frozen):
    """Containment of a plugin controller (docs/plugins.md).

    A step that raises, returns NaN/inf or a finite angle beyond ``u_max_deg``, or takes
    longer than ``budget_ts`` x Ts is counted by kind; the command sent is the last valid one
    (raise, NaN/inf, overrun) or the angle clipped to +-u_max (out of range).  ``clock``:
    ``cpu`` measures the step's thread CPU time (a loaded host does not make a step slow),
    ``wall`` its wall time (what a realtime schedule sees; depends on the host's load).
    ``budget_ts: null`` disables the time check.  ``hang_s`` is the wall-clock watchdog
    of one step (a step that never returns cannot be measured by its budget).
    """

    budget_ts: Annotated[float, Field(gt=0, le=100)] | None = 1.0
    clock: Literal["cpu", "wall"] = "cpu"
    hang_s: Annotated[float, Field(gt=0, le=3600)] | None = Field(
        default=30.0,
        description=(
            "Wall-clock watchdog: a plugin step still running after this many seconds (a "
            "hang, a sleep) ends the run with 'controller step hung for N s at step K', in "
            "sim and on the bench. null: no watchdog."
        ),
    )


class ControllerConfig(Frozen):
    """The controller and its parameters (defaults: G's MPC; docs/modelling.md).

    ``kind`` picks a built-in (the four predictive controllers of the paper, the textbook
    baselines ``stanley``, ``pure-pursuit`` and ``lqr-preview``) or ``plugin``: then
    ``plugin`` names the factory (``package.module:factory``, or the name of an entry point
    in the group ``hilbench.controllers``) and ``params`` is handed to it (docs/plugins.md).
    The baselines read their gains from ``params`` too (docs/modelling.md).
    """

    kind: Literal[
        "mpc",
        "ampc",
        "um-ampc",
        "delay-predictor",
        "stanley",
        "pure-pursuit",
        "lqr-preview",
        "plugin",
    ] = "mpc"
    solver: Literal["daqp", "osqp"] = "daqp"  # daqp: dense active set (exact); osqp: ADMM
    np: Annotated[int, Field(ge=1, le=200)] | None = Field(
        default=None,
        description=(
            "Prediction horizon, periods (or give np_s, not both). Neither: np_s = "
            f"{DEFAULT_NP_S} s. For AMPC / UM-AMPC only the start; Eq. 8 adapts it."
        ),
    )
    nc: Annotated[int, Field(ge=1, le=200)] | None = Field(
        default=None,
        description=f"Control horizon, periods (or give nc_s, not both). Neither: nc_s = "
        f"{DEFAULT_NC_S} s.",
    )
    q_yaw: Annotated[Weight, Field(ge=0)] = 2000.0
    q_y: Annotated[Weight, Field(ge=0)] = 10000.0
    r_du: Annotated[Weight, Field(gt=0)] = 5e5
    rho: Annotated[Weight, Field(gt=0)] = 1e5
    slack_max: NonNeg = 1.0
    hard_penalty: Annotated[float, Field(ge=1, le=1e12)] = 1e4
    constraint_points: Annotated[int, Field(ge=0, le=500)] = 8  # 0: every prediction step
    u_max_deg: Annotated[float, Field(gt=0, le=45)] = 10.0
    du_max_rad_per_s: Pos = 0.0148 / 0.05
    taylor_order: Annotated[int, Field(ge=0, le=10)] = 2
    horizon: HorizonConfig = HorizonConfig()
    delay_estimator: DelayEstimatorConfig = DelayEstimatorConfig()
    constraints: ConstraintConfig = ConstraintConfig()
    osqp: OsqpConfig = OsqpConfig()
    daqp: DaqpConfig = DaqpConfig()
    np_s: Annotated[float, Field(gt=0, le=10)] | None = Field(
        default=None,
        description="Prediction horizon as a preview time, s: Np = round(np_s / Ts) (or np).",
    )
    nc_s: Annotated[float, Field(gt=0, le=10)] | None = Field(
        default=None,
        description="Control horizon as a time, s: Nc = round(nc_s / Ts), >= 1 (or nc).",
    )
    r_du_ts_ref_s: Annotated[float, Field(ge=0.001, le=0.2)] | None = Field(
        default=0.02,
        description=(
            "Ts at which r_du is the weight: the QP uses r_du (r_du_ts_ref_s / Ts)^2, so the "
            "cost keeps its continuous-time balance of tracking against steering rate at any Ts "
            "(docs/modelling.md). null: r_du per step as given."
        ),
    )
    plugin: Annotated[str, Field(min_length=1, max_length=300)] | None = None
    params: dict[str, Any] = Field(default_factory=dict)
    guard: ControllerGuardConfig = ControllerGuardConfig()

    @model_validator(mode="after")
    def _nc(self) -> ControllerConfig:
        if self.np is not None and self.np_s is not None:
            raise ValueError("give np (periods) or np_s (seconds), not both")
        if self.nc is not None and self.nc_s is not None:
            raise ValueError("give nc (periods) or nc_s (seconds), not both")
        if self.np is not None and self.nc is not None and self.nc > self.np:
            raise ValueError("nc must not exceed np")
        if self.np_s is not None and self.nc_s is not None and self.nc_s > self.np_s:
            raise ValueError("nc_s must not exceed np_s")
        if self.kind == "plugin" and self.plugin is None:
            raise ValueError("kind 'plugin' needs plugin (package.module:factory or a name)")
        return self

    def horizons(self, ts: float) -> tuple[int, int]:
        """(Np, Nc) in periods of ``ts``: np / nc as given, else round(np_s / ts) and
        round(nc_s / ts) (defaults DEFAULT_NP_S, DEFAULT_NC_S), Np in [1, 200], Nc in [1, Np]."""
        np_ = self.np if self.np is not None else steps_of(self.np_s or DEFAULT_NP_S, ts)
        nc = self.nc if self.nc is not None else steps_of(self.nc_s or DEFAULT_NC_S, ts)
        return np_, min(nc, np_)

    def r_du_at(self, ts: float) -> float:
        """The per-step weight of du at ``ts`` (r_du scaled from r_du_ts_ref_s)."""
        if self.r_du_ts_ref_s is None or self.r_du_ts_ref_s == ts:
            return self.r_du
        return self.r_du * (self.r_du_ts_ref_s / ts) ** 2


# Eq. 8: the adaptive horizon a HorizonConfig resolves to at an operating point.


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
    ``scaling: paper``; [preview_min_s, preview_max_s] in periods with ``scaling: time`` or
    ``base``."""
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
    (:func:`horizon_bounds`).  ``scaling: base`` (the default): the preview is
    preview_base_s + (Eq. 8 - b1 - b2 - b3) x ts_ref_s seconds, i.e. Eq. 8's slopes in Vx',
    C' and tau' (periods of the fitted Ts) added to a base preview, in periods of ``ts``,
    clipped to the same bounds.  Either way Nc = round(Np / n) in [1, Np]; with ``base``
    at most ``nc_max_s`` in periods too (the field's description says why).
    """
    raw = eq8_periods(cfg, vx=vx, curvature=curvature, tau_s=tau_s)
    if cfg.scaling == "base":  # the terms' preview time on top of the base preview
        t = cfg.ts_ref_s if ts is None else ts
        raw = (cfg.preview_base_s + (raw - cfg.b1 - cfg.b2 - cfg.b3) * cfg.ts_ref_s) / t
    elif cfg.scaling == "time" and ts is not None and ts != cfg.ts_ref_s:
        raw = raw * cfg.ts_ref_s / ts
    lo, hi = horizon_bounds(cfg, ts)
    if not math.isfinite(raw):  # cannot happen within the scenario's bounds; never a crash
        raw = lo if raw < 0 else hi
    np_ = min(max(round(raw), lo), hi)
    nc = max(1, min(np_, round(np_ / cfg.n)))
    if cfg.scaling == "base" and cfg.nc_max_s is not None:
        nc = max(1, min(nc, steps_of(cfg.nc_max_s, cfg.ts_ref_s if ts is None else ts)))
    return np_, nc
