"""The scenario: a frozen, validated pydantic model.  Nothing else configures a run.

Every field has a unit in its name or its description; ``hilbench schema`` prints the JSON
schema generated from these classes.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, field_validator, model_validator

from hilbench.scenario.controller import (
    DEFAULT_NC_S,
    DEFAULT_NP_S,
    MAX_STEPS,
    ConstraintConfig,
    ControllerConfig,
    ControllerGuardConfig,
    DaqpConfig,
    DelayEstimatorConfig,
    HorizonConfig,
    OsqpConfig,
    steps_of,
)
from hilbench.scenario.faults import (
    CorruptConfig,
    DuplicateConfig,
    FaultsConfig,
    GilbertElliottConfig,
    LossConfig,
    OutageConfig,
    ReorderConfig,
)
from hilbench.scenario.fields import DelayS, Frozen, NonNeg
from hilbench.scenario.network import BusTimingConfig, RestbusItem
from hilbench.scenario.plant import (
    PLANT_INPUTS,
    PLANT_OPTIONAL_OUTPUTS,
    PLANT_OUTPUTS,
    PLANT_START,
    FmuVar,
    FmuVariable,
    PlantConfig,
)

__all__ = [
    "DEFAULT_NC_S",
    "DEFAULT_NP_S",
    "MAX_STEPS",
    "PLANT_INPUTS",
    "PLANT_OPTIONAL_OUTPUTS",
    "PLANT_OUTPUTS",
    "PLANT_START",
    "BusConfig",
    "BusTimingConfig",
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


class TrackConfig(Frozen):
    """Reference path.  ``iso3888-centreline`` is the paper's target (ISO 3888-2 DLC)."""

    kind: Literal[
        "iso3888-centreline",
        "iso3888-followable",
        "tanh",
        "waypoints",
        "iso3888-1-centreline",
        "circle",
        "opendrive",
        "commonroad",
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
            "waypoints_file on load; when given, the file is not read). Any direction."
        ),
    )
    smoothing: NonNeg | None = Field(
        default=None,
        description=(
            "kind waypoints: null = natural cubic spline through the points; a number = the "
            "penalty lam of scipy's make_smoothing_spline (larger: smoother, off the points)."
        ),
    )
    closed: bool = Field(
        default=False,
        description="kind waypoints: a closed circuit (periodic spline back to the first point).",
    )
    radius_m: Annotated[float, Field(gt=1, le=400)] = Field(
        default=100.0,
        description=(
            "kind circle: the radius, m (from the origin heading +x, turning left; at most "
            "400 m: the bus carries y within +-838 m)."
        ),
    )
    laps: Annotated[int, Field(ge=1, le=30)] = Field(
        default=1,
        description=(
            "Laps of a closed path (kind circle, or waypoints with closed: true); at most 30: "
            "the bus carries the yaw angle within +-214 rad."
        ),
    )

    file: str | None = Field(
        default=None,
        description=(
            "kind opendrive: the OpenDRIVE road (.xodr); kind commonroad: the CommonRoad "
            "scenario (.xml); relative to the scenario file (inside its directory tree or the "
            "repository's scenarios/, where scenarios/roads/ holds the shipped roads; "
            "docs/roads.md)."
        ),
    )
    road: str | None = Field(
        default=None, description="kind opendrive: the road id; null = the file's first road."
    )
    lane: Annotated[int, Field(ge=-100, le=100)] | None = Field(
        default=None,
        description=(
            "kind opendrive: the lane id (< 0 right of the reference line, > 0 left, driven "
            "in the traffic direction of the road's rule); null = the first drivable lane "
            "right of the reference line (-1 on most roads)."
        ),
    )
    s_start: NonNeg | None = Field(
        default=None, description="kind opendrive: reference-line s where the path starts (m)."
    )
    s_end: NonNeg | None = Field(
        default=None,
        description="kind opendrive: reference-line s where the path ends (m); null = the end.",
    )
    successors: Annotated[int, Field(ge=0, le=1000)] = Field(
        default=0,
        description=(
            "kind opendrive: how many roads to follow after the first along the successor "
            "links, each whole (a closed circuit is its own successor: 1 = two laps); "
            "not with s_start / s_end."
        ),
    )
    lanelets: list[int] | None = Field(
        default=None,
        description=(
            "kind commonroad: lanelet ids in driving order, each a successor of the one "
            "before; null = the planning problem's route."
        ),
    )
    planning_problem: int | None = Field(
        default=None,
        description="kind commonroad: the planning problem id of the route; null = the first.",
    )

    @model_validator(mode="after")
    def _waypoints(self) -> TrackConfig:
        if self.kind == "waypoints" and self.waypoints is None and not self.waypoints_file:
            raise ValueError("kind 'waypoints' needs waypoints_file (or waypoints)")
        if self.laps != 1 and not (self.kind == "circle" or self.closed):
            raise ValueError(
                f"laps {self.laps} needs a closed path (kind circle, or waypoints with "
                f"closed: true), got kind {self.kind!r}"
            )
        return self

    @field_validator("road", mode="before")
    @classmethod
    def _road_id(cls, v: object) -> object:
        """A road id written as a YAML number (``road: 1``) is the id "1"."""
        return str(v) if isinstance(v, int) and not isinstance(v, bool) else v

    @model_validator(mode="after")
    def _roads(self) -> TrackConfig:
        road_fields = {
            "opendrive": ("road", "lane", "s_start", "s_end"),
            "commonroad": ("lanelets", "planning_problem"),
        }
        if self.kind in road_fields and not self.file:
            raise ValueError(f"kind '{self.kind}' needs file (the road file)")
        if self.file and self.kind not in road_fields:
            raise ValueError("file: only for kinds 'opendrive', 'commonroad' (waypoints_file)")
        for kind, names in road_fields.items():
            given = [n for n in names if getattr(self, n) is not None]
            if given and self.kind != kind:
                raise ValueError(f"{', '.join(given)}: only for kind '{kind}'")
        if self.successors and self.kind != "opendrive":
            raise ValueError("successors: only for kind 'opendrive'")
        if self.successors and (self.s_start is not None or self.s_end is not None):
            raise ValueError("successors: expected no s_start / s_end with it (roads whole)")
        if self.lane == 0:
            raise ValueError("lane: expected a lane id other than 0 (the centre lane)")
        if self.s_start is not None and self.s_end is not None and self.s_end <= self.s_start:
            raise ValueError("s_end: expected a value > s_start")
        if self.lanelets is not None and not self.lanelets:
            raise ValueError("lanelets: expected at least one lanelet id (or null: the route)")
        return self


class VehicleConfig(Frozen):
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


class DelayConfig(Frozen):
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


class SbwConfig(Frozen):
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


class BusConfig(Frozen):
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
            "CLK_Ack_VCU of one tick, from the plant's CLK_Tick SAMPLE of that tick; then "
            "the run stops with an error naming the tick (metrics.json complete: false, "
            "bus.log kept). Realtime: silence is counted "
            "as missed periods, never an error."
        ),
    )
    stall_s: Annotated[float, Field(gt=0, le=3600)] = Field(
        default=60.0,
        description=(
            "The longest wall time a node may make no progress (its CPU time still, no frame "
            "on the bus, no line to the launcher) while starting, running or stopping; then "
            "the run fails naming it (docs/bench.md, 'Wall-clock limits')."
        ),
    )
    stop_grace_s: Annotated[float, Field(gt=0, le=600)] = Field(
        default=2.0,
        description=(
            "After a stop request (Ctrl-C, SIGTERM, a node's failure): the longest wall time a "
            "node may neither run nor use CPU before it is killed; a node that is still "
            "working (runnable, its CPU time growing) is waited for."
        ),
    )
    dbc_file: str | None = Field(
        default=None,
        description=(
            "DBC for the codec, relative to the scenario file (inside its directory tree or "
            "the repository's dbc/). null: the repository's dbc/hilbench.dbc."
        ),
    )

    timing: BusTimingConfig | None = Field(
        default=None,
        description="the bus's own timing (docs/network.md); null: none, every frame arrives "
        "when it is sent",
    )
    restbus: list[RestbusItem] = Field(
        default_factory=list,
        description="background traffic from its own senders (needs bus.timing)",
    )

    @model_validator(mode="after")
    def _restbus_needs_timing(self) -> BusConfig:
        if self.restbus and self.timing is None:
            raise ValueError("expected bus.timing when bus.restbus is given")
        return self

    @field_validator("external")
    @classmethod
    def _unique_external(cls, v: list[str]) -> list[str]:
        if len(set(v)) != len(v):
            raise ValueError(f"expected each node once, got {v}")
        return v


class ClockConfig(Frozen):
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


class Scenario(Frozen):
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
