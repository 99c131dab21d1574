"""The scenario: a frozen, validated pydantic model.  Nothing else configures a run.

Every field has a unit in its name or its description; ``hilbench schema`` prints the JSON
schema generated from these classes.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

__all__ = [
    "DEFAULT_NC_S",
    "DEFAULT_NP_S",
    "MAX_STEPS",
    "PLANT_INPUTS",
    "PLANT_OPTIONAL_OUTPUTS",
    "PLANT_OUTPUTS",
    "PLANT_START",
    "BusConfig",
    "ClockConfig",
    "ConstraintConfig",
    "ControllerConfig",
    "ControllerGuardConfig",
    "CorruptConfig",
    "DaqpConfig",
    "DelayConfig",
    "DelayEstimatorConfig",
    "DuplicateConfig",
    "FaultsConfig",
    "FmuVar",
    "FmuVariable",
    "GilbertElliottConfig",
    "HorizonConfig",
    "LossConfig",
    "OsqpConfig",
    "OutageConfig",
    "PlantConfig",
    "ReorderConfig",
    "SbwConfig",
    "Scenario",
    "TrackConfig",
    "VehicleConfig",
    "steps_of",
]

Pos = Annotated[float, Field(gt=0)]
NonNeg = Annotated[float, Field(ge=0)]
Prob = Annotated[float, Field(ge=0, le=1)]
Coeff = Annotated[
    float,
    Field(
        ge=-1e4,
        le=1e4,
        description=(
            "Eq. 8 coefficient (Table 4); |value| <= 1e4, far beyond the PSO search box, so "
            "Np stays a finite number of steps."
        ),
    ),
]
Weight = Annotated[
    float,
    Field(
        le=1e12,
        description=(
            "Cost weight; at most 1e12: weights further apart than that leave the QP's "
            "Hessian beyond double precision and every solve fails."
        ),
    ),
]
DelayS = Annotated[
    float,
    Field(
        le=10,
        description=(
            "Delay parameter [s], at most 10 s (as faults.reorder.extra_delay_s): a longer "
            "gateway delay is a link outage, modelled by faults.outages."
        ),
    ),
]


class _Frozen(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class TrackConfig(_Frozen):
    """Reference path.  ``iso3888-centreline`` is the paper's target (ISO 3888-2 DLC)."""

    kind: Literal[
        "iso3888-centreline", "iso3888-followable", "tanh", "waypoints", "iso3888-1-centreline"
    ] = "iso3888-centreline"
    lead_in_m: Annotated[float, Field(ge=100, le=10000)] = 100.0
    run_out_m: Annotated[float, Field(ge=0, le=10000)] = 60.0
    vehicle_width_m: Annotated[float, Field(gt=0.5, lt=3.0)] = 1.8
    waypoints_file: str | None = Field(
        default=None,
        description=(
            "kind waypoints: CSV of x,y[,speed] (m, m/s; '#' comments, optional header), "
            "relative to the scenario file (inside its directory tree or the repository's "
            "scenarios/). Read when the scenario is loaded and carried inline in waypoints."
        ),
    )
    waypoints: list[list[float]] | None = Field(
        default=None,
        description=(
            "kind waypoints: the points [[x, y(, speed)], ...] inline (filled from "
            "waypoints_file on load; when given, the file is not read). x must increase."
        ),
    )
    smoothing: NonNeg | None = Field(
        default=None,
        description=(
            "kind waypoints: null = natural cubic spline through the points; a number = the "
            "penalty lam of scipy's make_smoothing_spline (larger: smoother, off the points)."
        ),
    )

    @model_validator(mode="after")
    def _waypoints(self) -> TrackConfig:
        if self.kind == "waypoints" and self.waypoints is None and not self.waypoints_file:
            raise ValueError("kind 'waypoints' needs waypoints_file (or waypoints)")
        return self


class VehicleConfig(_Frozen):
    """Overrides of the plant's vehicle parameters (defaults and sources: docs/plant.md)."""

    mass_kg: Annotated[float, Field(gt=100, lt=50000)] = 1416.0
    iz_kgm2: Annotated[float, Field(gt=10, lt=1e6)] = 1523.0
    lf_m: Annotated[float, Field(gt=0.1, lt=10)] = 1.016
    lr_m: Annotated[float, Field(gt=0.1, lt=10)] = 1.562
    cf_n_per_rad: Annotated[float, Field(gt=1000, lt=1e7)] = 96415.0
    cr_n_per_rad: Annotated[float, Field(gt=1000, lt=1e7)] = 80417.0
    mu: Annotated[float, Field(gt=0.05, le=1.5)] = 0.85
    cg_height_m: Annotated[float, Field(ge=0, lt=3)] = 0.55
    track_width_m: Annotated[float, Field(gt=0.5, lt=3)] = 1.55
    steering_ratio: Annotated[float, Field(gt=1, lt=50)] = 18.0


class FmuVariable(_Frozen):
    """One FMU variable of the plant's variable map: ``fmu = scale * hilbench + offset``.

    In YAML a bare name stands for ``{name: NAME}`` (scale 1, offset 0).

    hilbench's side is in SI units (m, rad, m/s, rad/s, m/s^2); ``scale`` and ``offset``
    convert to the FMU's (a yaw angle in degrees: ``scale: 57.29577951308232``).
    """

    name: Annotated[str, Field(min_length=1, max_length=1000)]
    scale: float = 1.0
    offset: float = 0.0

    @model_validator(mode="before")
    @classmethod
    def _name_only(cls, data: object) -> object:
        return {"name": data} if isinstance(data, str) else data

    @model_validator(mode="after")
    def _scale(self) -> FmuVariable:
        if self.scale == 0.0:
            raise ValueError("scale must not be 0")
        return self


FmuVar = FmuVariable
"""A variable map entry: a :class:`FmuVariable`, or in YAML just its name (scale 1, offset 0)."""

PLANT_INPUTS = ("steer_angle",)
"""Inputs of an FMU plant: the target front-wheel angle, rad (every one must be mapped)."""
PLANT_OUTPUTS = ("x", "y", "psi", "vx", "vy", "yaw_rate")
"""Outputs every FMU plant must map (ground-frame pose, body velocities, yaw rate)."""
PLANT_OPTIONAL_OUTPUTS = ("steer_angle", "steer_rate", "ay", "alpha_f", "alpha_r")
"""Outputs an FMU plant may map (unmapped: the commanded angle, 0, vx * yaw_rate, 0, 0)."""
PLANT_START = ("x", "y", "psi", "vx")
"""Start values an FMU plant may map (parameters or inputs set before initialisation)."""


class PlantConfig(_Frozen):
    """The plant: its kind and integration step (docs/plant.md).

    ``single-track``: hilbench's own model (``vehicle.*``); ``commonroad-mb``: the
    CommonRoad multi-body model (``vehicle.*`` mapped where the meaning is the same);
    ``fmu``: an FMI 2.0 co-simulation FMU (``fmu_file``, relative to the scenario file)
    stepped every ``dt_s`` through the variable maps ``inputs``, ``outputs`` and ``start``,
    with ``parameters`` set before initialisation.
    """

    kind: Literal["single-track", "commonroad-mb", "fmu"] = "single-track"
    dt_s: Annotated[float, Field(gt=0, le=0.01)] = 0.001
    fmu_file: str | None = Field(
        default=None,
        description=(
            "FMI 2.0 co-simulation FMU (kind fmu), relative to the scenario file (inside its "
            "directory tree or the repository's scenarios/)."
        ),
    )
    inputs: dict[Literal["steer_angle"], FmuVar] = Field(
        default_factory=dict,
        description="FMU inputs by hilbench quantity: steer_angle (target front-wheel angle, rad).",
    )
    outputs: dict[
        Literal[
            "x",
            "y",
            "psi",
            "vx",
            "vy",
            "yaw_rate",
            "steer_angle",
            "steer_rate",
            "ay",
            "alpha_f",
            "alpha_r",
        ],
        FmuVar,
    ] = Field(
        default_factory=dict,
        description=(
            "FMU outputs by hilbench quantity: x, y (m), psi (rad), vx, vy (m/s), yaw_rate "
            "(rad/s) required; steer_angle (rad), steer_rate (rad/s), ay (m/s^2), alpha_f, "
            "alpha_r (axle slip angles, rad) optional."
        ),
    )
    start: dict[Literal["x", "y", "psi", "vx"], FmuVar] = Field(
        default_factory=dict,
        description=(
            "FMU parameters (or inputs) set to the start pose x, y (m), psi (rad) and speed "
            "vx (m/s) before initialisation; unmapped ones keep the FMU's own start values."
        ),
    )

    parameters: dict[Annotated[str, Field(min_length=1, max_length=1000)], float] = Field(
        default_factory=dict,
        description="FMU parameters (Real, by variable name) set before initialisation, FMU units.",
    )

    @model_validator(mode="after")
    def _kind(self) -> PlantConfig:
        if self.kind != "fmu":
            fmu_only = ("fmu_file", "inputs", "outputs", "start", "parameters")
            used = [f for f in fmu_only if getattr(self, f)]
            if used:
                names = ", ".join(used)
                raise ValueError(f"kind {self.kind!r} does not use {names} (kind fmu does)")
            return self
        if not self.fmu_file:
            raise ValueError("kind 'fmu' needs fmu_file")
        missing = [q for q in PLANT_INPUTS if q not in self.inputs]
        if missing:
            raise ValueError(f"kind 'fmu' needs inputs for {', '.join(missing)}")
        missing = [q for q in PLANT_OUTPUTS if q not in self.outputs]
        if missing:
            raise ValueError(f"kind 'fmu' needs outputs for {', '.join(missing)}")
        return self


class HorizonConfig(_Frozen):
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
    scaling: Literal["paper", "time"] = Field(
        default="time",
        description=(
            "paper: Eq. 8's Np in periods of the run's Ts, clipped to [np_min, np_max] (the "
            "paper's form). time: Eq. 8 gives periods of ts_ref_s (the Ts its coefficients were "
            "fitted at), i.e. a preview time Np ts_ref_s; the run uses that time in its own "
            "periods, clipped to [preview_min_s, preview_max_s] (docs/modelling.md)."
        ),
    )
    ts_ref_s: Annotated[float, Field(ge=0.001, le=0.2)] = Field(
        default=0.02, description="Ts Eq. 8's coefficients were fitted at (time scaling), s."
    )
    preview_min_s: Annotated[float, Field(gt=0, le=10)] = Field(
        default=0.8, description="Shortest preview Np Ts of the time scaling, s."
    )
    preview_max_s: Annotated[float, Field(gt=0, le=10)] = Field(
        default=1.6, description="Longest preview Np Ts of the time scaling, s."
    )

    @model_validator(mode="after")
    def _range(self) -> HorizonConfig:
        if self.np_min > self.np_max:
            raise ValueError("np_min must not exceed np_max")
        if self.preview_min_s > self.preview_max_s:
            raise ValueError("preview_min_s must not exceed preview_max_s")
        return self


class DelayEstimatorConfig(_Frozen):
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


class ConstraintConfig(_Frozen):
    """State limits of Eq. 18 (all controllers; "hard": penalised 1e4x harder than a_y)."""

    sideslip_max_deg: Pos = 12.0
    tyre_slip_max_deg: Pos = 2.5
    lateral_accel_soft_g: Pos = 0.9
    enabled: bool = True


class OsqpConfig(_Frozen):
    """OSQP settings."""

    max_iter: Annotated[int, Field(ge=1, le=1000000)] = 4000
    eps_abs: Pos = 1e-4
    eps_rel: Pos = 1e-4
    polish: bool = False


class DaqpConfig(_Frozen):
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


class ControllerGuardConfig(_Frozen):
    """Containment of a plugin controller (docs/plugins.md).

    A step that raises, returns NaN/inf or a finite angle beyond ``u_max_deg``, or takes
    longer than ``budget_ts`` x Ts is counted by kind; the command sent is the last valid one
    (raise, NaN/inf, overrun) or the angle clipped to +-u_max (out of range).  ``clock``:
    ``cpu`` measures the step's thread CPU time (a loaded host does not make a step slow),
    ``wall`` its wall time (what a realtime schedule sees; depends on the host's load).
    ``budget_ts: null`` disables the time check.
    """

    budget_ts: Annotated[float, Field(gt=0, le=100)] | None = 1.0
    clock: Literal["cpu", "wall"] = "cpu"


class ControllerConfig(_Frozen):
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


class DelayConfig(_Frozen):
    """Gateway delay of the target-angle frames.

    ``kind`` picks the distribution.  The peak (``peak_s`` or ``peak_ts``, multiples of Ts,
    as the paper's "peak 1, 2, 3 Ts") clips the draws to [0, peak]: ``clip: truncate``
    redraws (the distribution conditioned on [0, peak]), ``clip: saturate`` takes
    min(draw, peak).  Parameters left out default from the peak: gaussian mean peak/2,
    std peak/6; uniform [0, peak]; exponential scale peak/3; rayleigh scale peak/3.
    ``trace`` reads one delay in seconds per line from ``trace_file`` (relative to the
    scenario file) and repeats it.  Every delay parameter is at most 10 s, the bound of
    ``faults.reorder.extra_delay_s``: a longer gateway delay is a link outage
    (``faults.outages``), and a 1e300 s peak would only give a run without a command.
    """

    kind: Literal["none", "constant", "gaussian", "uniform", "exponential", "rayleigh", "trace"] = (
        "none"
    )
    peak_s: Annotated[DelayS, Field(gt=0)] | None = Field(
        default=None,
        description=(
            "Peak [s], at most 10 s (as faults.reorder.extra_delay_s): a longer gateway delay "
            "is a link outage, modelled by faults.outages."
        ),
    )
    peak_ts: Annotated[float, Field(gt=0, le=500)] | None = Field(
        default=None,
        description=(
            "Peak in multiples of Ts, at most 500 (10 s at Ts = 20 ms; a longer gateway delay "
            "is a link outage, modelled by faults.outages)."
        ),
    )
    clip: Literal["truncate", "saturate"] = "truncate"
    mean_s: Annotated[DelayS, Field(ge=0)] | None = None
    std_s: Annotated[DelayS, Field(gt=0)] | None = None
    low_s: Annotated[DelayS, Field(ge=0)] | None = None
    high_s: Annotated[DelayS, Field(ge=0)] | None = None
    scale_s: Annotated[DelayS, Field(gt=0)] | None = None
    value_s: Annotated[DelayS, Field(ge=0)] | None = None
    trace_file: str | None = None

    @model_validator(mode="after")
    def _check(self) -> DelayConfig:
        if self.peak_s is not None and self.peak_ts is not None:
            raise ValueError("give peak_s or peak_ts, not both")
        if self.kind == "constant" and self.value_s is None:
            raise ValueError("kind 'constant' needs value_s")
        if self.kind == "trace" and not self.trace_file:
            raise ValueError("kind 'trace' needs trace_file")
        needs_peak = {
            "gaussian": ("mean_s", "std_s"),
            "uniform": ("high_s",),
            "exponential": ("scale_s",),
            "rayleigh": ("scale_s",),
        }
        fields = needs_peak.get(self.kind, ())
        if (
            self.peak_s is None
            and self.peak_ts is None
            and any(getattr(self, f) is None for f in fields)
        ):
            raise ValueError(f"kind '{self.kind}' needs peak_s or peak_ts, or {', '.join(fields)}")
        if self.low_s is not None and self.high_s is not None and self.low_s >= self.high_s:
            raise ValueError("low_s must be below high_s")
        return self

    def peak(self, ts: float) -> float | None:
        """The clip value in seconds, or None."""
        if self.peak_s is not None:
            return self.peak_s
        if self.peak_ts is not None:
            return self.peak_ts * ts
        return None


class SbwConfig(_Frozen):
    """Steer-by-wire node: mailbox sampled only at its cycle starts (phase + j cycle).

    E2E (docs/faults.md): an SBW_TargetAngle with a bad CRC, a repeated alive counter or a
    counter jump outside ``counter_window`` is rejected and counted.  After
    ``timeout_cycles`` cycle starts in a row without a valid command the SBW takes its
    ``safe_reaction``: ``hold`` keeps the last valid command, ``ramp-to-zero`` ramps the
    target to 0 at the actuator's rate limit; the next valid command ends it.
    """

    cycle_s: Annotated[float, Field(gt=0, le=1)] | None = Field(
        default=None,
        description=(
            "SBW cycle [s] (null: equal to Ts), at most 1 s: five periods at the longest Ts; "
            "an actuator that samples its command less often steers nothing in a run."
        ),
    )
    phase_s: Annotated[float, Field(ge=0, le=1)] = Field(
        default=0.0, description="Offset of the first SBW cycle start [s], at most 1 s."
    )
    policy: Literal["newest-arrival", "newest-seq"] = "newest-arrival"
    timeout_cycles: Annotated[int, Field(ge=1, le=100000)] = Field(
        default=10, description="SBW cycle starts without a valid command before the safe reaction."
    )
    safe_reaction: Literal["hold", "ramp-to-zero"] = Field(
        default="hold", description="What the SBW does after timeout_cycles without a command."
    )
    counter_window: Annotated[int, Field(ge=1, le=7)] | None = Field(
        default=None,
        description=(
            "Alive-counter window: forward jumps 1..W and frames up to W behind the newest are "
            "plausible. null: derived from the delay bound, min(7, max(2, ceil(bound/Ts) + 1))."
        ),
    )


class BusConfig(_Frozen):
    """CAN bus for ``hilbench run`` (``auto``: socketcan on vcan0 if present, else virtual)."""

    interface: Literal["auto", "virtual", "socketcan", "udp-netns"] = "auto"
    channel: str = "vcan0"
    external: list[Literal["vcu"]] = Field(
        default_factory=list,
        description=(
            "Nodes another process or device provides (hilbench run --external): [vcu] "
            "starts gateway, SBW/plant and recorder only and leaves the VCU to whatever "
            "speaks the DBC on the bus (docs/can.md, 'External VCU')."
        ),
    )
    external_start_s: Annotated[float, Field(gt=0, le=3600)] = Field(
        default=60.0,
        description=(
            "External VCU: the longest wall time the plant waits, before START, for its first "
            "HB_VCU or VCU_TargetAngle frame; then the run fails with one line."
        ),
    )
    external_timeout_s: Annotated[float, Field(gt=0, le=600)] = Field(
        default=5.0,
        description=(
            "External VCU, lockstep: the longest wall time the gateway waits for the "
            "CLK_Ack_VCU of one tick; then the run stops with an error naming the tick "
            "(metrics.json complete: false, bus.log kept). Realtime: silence is counted "
            "as missed periods, never an error."
        ),
    )
    dbc_file: str | None = Field(
        default=None,
        description=(
            "DBC for the codec, relative to the scenario file (inside its directory tree or "
            "the repository's dbc/). null: the repository's dbc/hilbench.dbc."
        ),
    )

    @field_validator("external")
    @classmethod
    def _unique_external(cls, v: list[str]) -> list[str]:
        if len(set(v)) != len(v):
            raise ValueError(f"expected each node once, got {v}")
        return v


class LossConfig(_Frozen):
    """Bernoulli loss (netem ``loss p``): each command is dropped with probability ``p``."""

    p: Prob = 0.0


class GilbertElliottConfig(_Frozen):
    """Gilbert-Elliott burst loss (netem ``loss gemodel p r 1-h 1-k``), one step per command.

    A two-state Markov chain (good, bad) moves first (good -> bad with ``p_good_to_bad``,
    bad -> good with ``p_bad_to_good``); the command is then lost with ``loss_in_good`` or
    ``loss_in_bad`` of the new state.  It starts good.
    """

    p_good_to_bad: Prob = 0.0
    p_bad_to_good: Prob = 1.0
    loss_in_good: Prob = 0.0
    loss_in_bad: Prob = 1.0


class DuplicateConfig(_Frozen):
    """Duplication (netem ``duplicate p``): a second copy is forwarded right after the first."""

    p: Prob = 0.0


class ReorderConfig(_Frozen):
    """Reordering: with probability ``p`` a command is held ``extra_delay_s`` longer."""

    p: Prob = 0.0
    extra_delay_s: Annotated[float, Field(ge=0, le=10)] = 0.0


class CorruptConfig(_Frozen):
    """Corruption (netem ``corrupt p``): ``bits`` distinct payload bits of a copy flipped.

    Patterns the CRC8 could not detect (possible from 3 bits on) are redrawn, so every
    corrupted frame is detectably corrupt (docs/faults.md).
    """

    p: Prob = 0.0
    bits: Annotated[int, Field(ge=1, le=32)] = 1


class OutageConfig(_Frozen):
    """A link outage: no command whose release falls in [start_s, start_s + duration_s)."""

    start_s: Annotated[float, Field(ge=0, le=3600)] = 0.0
    duration_s: Annotated[float, Field(ge=0, le=3600)] = 0.0


class FaultsConfig(_Frozen):
    """Gateway fault injection on the command path (netem vocabulary, docs/faults.md).

    Every fault is off unless given.  Draws come from the scenario seed's own ``faults``
    stream, so the delays stay those of the fault-free run; ``hilbench sim`` and the bench
    inject identically.
    """

    loss: LossConfig | None = None
    gilbert_elliott: GilbertElliottConfig | None = None
    duplicate: DuplicateConfig | None = None
    reorder: ReorderConfig | None = None
    corrupt: CorruptConfig | None = None
    outages: list[OutageConfig] = Field(
        default_factory=list,
        description="List of {start_s, duration_s} windows [s] in which nothing is forwarded.",
    )

    @property
    def active(self) -> bool:
        """True when any fault is configured."""
        return any(
            x is not None
            for x in (self.loss, self.gilbert_elliott, self.duplicate, self.reorder, self.corrupt)
        ) or bool(self.outages)


class ClockConfig(_Frozen):
    """``lockstep``: virtual time, deterministic; ``realtime``: wall clock x dilation."""

    mode: Literal["lockstep", "realtime"] = "lockstep"
    dilation: Annotated[float, Field(ge=1, le=1000)] | Literal["auto"] = Field(
        default=1.0,
        description="wall seconds per simulated second (realtime); auto: the launcher measures "
        "the host before the run and picks the smallest factor that leaves every node's step "
        "within its budget, and writes it into the run's scenario.yaml",
    )
    probe: bool = Field(
        default=True,
        description="realtime: run the stall probe beside the nodes and attribute every "
        "deadline miss (host stall, bench overrun, other) in metrics.json",
    )

    @property
    def factor(self) -> float:
        """The numeric dilation (a run resolves ``auto`` before its nodes start)."""
        if isinstance(self.dilation, str):
            raise ValueError("clock.dilation: 'auto' must be resolved before the nodes start")
        return float(self.dilation)


class Scenario(_Frozen):
    """One run of the bench."""

    name: str = "scenario"
    description: str = ""
    seed: Annotated[int, Field(ge=0, le=2**63 - 1)] = 0
    speed_kmh: Annotated[float, Field(gt=0, le=300)] = 120.0
    ts_s: Annotated[float, Field(ge=0.005, le=0.1)] = Field(
        default=0.02,
        description="Control period Ts, s (0.005-0.1, where the default horizons are measured).",
    )
    duration_s: Annotated[float, Field(gt=0, le=3600)] | None = None
    track: TrackConfig = TrackConfig()
    vehicle: VehicleConfig = VehicleConfig()
    plant: PlantConfig = PlantConfig()
    controller: ControllerConfig = ControllerConfig()
    delay: DelayConfig = DelayConfig()
    sbw: SbwConfig = SbwConfig()
    bus: BusConfig = BusConfig()
    clock: ClockConfig = ClockConfig()
    faults: FaultsConfig = FaultsConfig()

    @model_validator(mode="after")
    def _check(self) -> Scenario:
        if self.plant.dt_s > self.ts_s:
            raise ValueError("plant.dt_s must not exceed ts_s")
        return self

    @property
    def vx_mps(self) -> float:
        return self.speed_kmh / 3.6

    @property
    def sbw_cycle_s(self) -> float:
        return self.sbw.cycle_s if self.sbw.cycle_s is not None else self.ts_s
