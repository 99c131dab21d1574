"""The scenario: a frozen, validated pydantic model.  Nothing else configures a run.

Every field has a unit in its name or its description; ``hilbench schema`` prints the JSON
schema generated from these classes.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

__all__ = [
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
]

Pos = Annotated[float, Field(gt=0)]
NonNeg = Annotated[float, Field(ge=0)]
Prob = Annotated[float, Field(ge=0, le=1)]


class _Frozen(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class TrackConfig(_Frozen):
    """Reference path.  ``iso3888-centreline`` is the paper's target (ISO 3888-2 DLC)."""

    kind: Literal["iso3888-centreline", "iso3888-followable", "tanh"] = "iso3888-centreline"
    lead_in_m: Annotated[float, Field(ge=100, le=10000)] = 100.0
    run_out_m: Annotated[float, Field(ge=0, le=10000)] = 60.0
    vehicle_width_m: Annotated[float, Field(gt=0.5, lt=3.0)] = 1.8


class VehicleConfig(_Frozen):
    """Overrides of the plant's vehicle parameters (REFERENCE.md defaults; see docs)."""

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


class PlantConfig(_Frozen):
    """Plant integration."""

    dt_s: Annotated[float, Field(gt=0, le=0.01)] = 0.001


class HorizonConfig(_Frozen):
    """Adaptive horizon of Eq. 8: Np = k1 Vx' + b1 + k2 C' + b2 + k3 tau' + b3 (Table 4).

    The primes are the normalisations the paper leaves open (see docs/modelling.md):
    Vx' = Vx / vx_ref_mps, C' = |curvature| / curvature_ref_per_m, tau' = tau / tau_ref_s.
    """

    k1: float = 5.32
    b1: float = 8.21
    k2: float = 0.05
    b2: float = 0.45
    k3: float = 0.23
    b3: float = 1.12
    vx_ref_mps: Pos = 120.0 / 3.6
    curvature_ref_per_m: Pos = 1.0
    tau_ref_s: Pos = 0.001
    np_min: Annotated[int, Field(ge=2, le=200)] = 5
    np_max: Annotated[int, Field(ge=2, le=200)] = 80
    n: Annotated[int, Field(ge=1, le=50)] = 4

    @model_validator(mode="after")
    def _range(self) -> HorizonConfig:
        if self.np_min > self.np_max:
            raise ValueError("np_min must not exceed np_max")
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
    """The controller and its parameters (defaults: G's MPC, REFERENCE.md).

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
    np: Annotated[int, Field(ge=1, le=200)] = 20
    nc: Annotated[int, Field(ge=1, le=200)] = 5
    q_yaw: NonNeg = 2000.0
    q_y: NonNeg = 10000.0
    r_du: Pos = 5e5
    rho: Pos = 1e5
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
    plugin: Annotated[str, Field(min_length=1, max_length=300)] | None = None
    params: dict[str, Any] = Field(default_factory=dict)
    guard: ControllerGuardConfig = ControllerGuardConfig()

    @model_validator(mode="after")
    def _nc(self) -> ControllerConfig:
        if self.nc > self.np:
            raise ValueError("nc must not exceed np")
        if self.kind == "plugin" and self.plugin is None:
            raise ValueError("kind 'plugin' needs plugin (package.module:factory or a name)")
        return self


class DelayConfig(_Frozen):
    """Gateway delay of the target-angle frames.

    ``kind`` picks the distribution.  The peak (``peak_s`` or ``peak_ts``, multiples of Ts,
    as the paper's "peak 1, 2, 3 Ts") clips the draws to [0, peak]: ``clip: truncate``
    redraws (the distribution conditioned on [0, peak]), ``clip: saturate`` takes
    min(draw, peak).  Parameters left out default from the peak: gaussian mean peak/2,
    std peak/6; uniform [0, peak]; exponential scale peak/3; rayleigh scale peak/3.
    ``trace`` reads one delay in seconds per line from ``trace_file`` (relative to the
    scenario file) and repeats it.
    """

    kind: Literal["none", "constant", "gaussian", "uniform", "exponential", "rayleigh", "trace"] = (
        "none"
    )
    peak_s: Pos | None = None
    peak_ts: Pos | None = None
    clip: Literal["truncate", "saturate"] = "truncate"
    mean_s: NonNeg | None = None
    std_s: Pos | None = None
    low_s: NonNeg | None = None
    high_s: NonNeg | None = None
    scale_s: Pos | None = None
    value_s: NonNeg | None = None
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

    cycle_s: Pos | None = None  # None: equal to Ts
    phase_s: NonNeg = 0.0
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
    dbc_file: str | None = Field(
        default=None,
        description=(
            "DBC for the codec, relative to the scenario file (inside its directory tree or "
            "the repository's dbc/). null: the repository's dbc/hilbench.dbc."
        ),
    )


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

    start_s: NonNeg = 0.0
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
    dilation: Annotated[float, Field(ge=1, le=1000)] = 1.0


class Scenario(_Frozen):
    """One run of the bench."""

    name: str = "scenario"
    description: str = ""
    seed: Annotated[int, Field(ge=0, le=2**63 - 1)] = 0
    speed_kmh: Annotated[float, Field(gt=0, le=300)] = 120.0
    ts_s: Annotated[float, Field(ge=0.001, le=0.2)] = 0.02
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
