"""The deterministic in-process simulation: the three cores wired directly, no bus.

The order of one period k mirrors the lockstep bench exactly: the plant publishes the state at
t_k; the VCU computes and sends its command (with the feedback of every SBW cycle before t_k);
the gateway draws the delay and the faults and releases every frame due before t_k+1, which
the SBW checks (CRC, alive counter) on arrival; the SBW latches at each of its cycle starts in
[t_k, t_k+1) and the plant integrates in between.  A corrupted frame is modelled as what the
SBW sees of it: a frame whose CRC fails (the gateway only draws bit patterns the CRC detects).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from contextlib import closing
from dataclasses import dataclass
from pathlib import Path

from hilbench.bus.codec import DEFAULT_DBC, Codec
from hilbench.bus.e2e import COUNTER_MODULO
from hilbench.bus.quantise import BusQuantiser
from hilbench.control.model import ModelParams
from hilbench.control.plugin import GuardedController
from hilbench.control.registry import build_controller
from hilbench.delay import SbwClock, SbwMailbox, make_sampler
from hilbench.delay.distributions import ConstantDelay, DelaySampler, NoDelay, TraceDelay
from hilbench.errors import BusError, ConfigError
from hilbench.faults.inject import FaultInjector
from hilbench.limits import PERIODS
from hilbench.metrics import build_run_metrics, write_metrics_json
from hilbench.plant import PlantError, Pose, make_plant
from hilbench.scenario import Scenario, dump_scenario
from hilbench.sim.cores import GatewayCore, LatchEvent, SbwPlantCore, VcuCore, sendable
from hilbench.sim.record import ControllerInfo, LatchInfo, RunRecorder, StepRecord, faults_block
from hilbench.sim.seeds import stream
from hilbench.track import Track, make_track
from hilbench.vehicle import VehicleParams

__all__ = [
    "Bench",
    "SimResult",
    "build_bench",
    "build_codec",
    "build_gateway",
    "build_sbw",
    "build_vcu",
    "check_periods",
    "controller_label",
    "counter_window",
    "latch_info",
    "max_steps",
    "simulate",
]

Progress = Callable[[int, int], None]
_REPO_DBC_DIR = DEFAULT_DBC.parent


@dataclass
class Bench:
    """Everything one run needs, built from a scenario."""

    scenario: Scenario
    track: Track
    params: VehicleParams
    vcu: VcuCore
    gateway: GatewayCore
    sbw: SbwPlantCore


@dataclass(frozen=True)
class SimResult:
    metrics: dict[str, object]
    steps: int
    out_dir: Path | None


def model_params(p: VehicleParams) -> ModelParams:
    """The controller's nominal model parameters: the plant's own (no mismatch by default)."""
    return ModelParams(mass=p.mass, iz=p.iz, lf=p.lf, lr=p.lr, cf=p.cf, cr=p.cr)


def controller_label(scn: Scenario) -> str:
    """The controller's name in metrics.json: the kind, or ``plugin:<spec>`` for a plugin."""
    cfg = scn.controller
    return f"plugin:{cfg.plugin}" if cfg.kind == "plugin" else cfg.kind


def build_vcu(scn: Scenario) -> VcuCore:
    """The VCU core: the scenario's controller on the scenario's track."""
    params = VehicleParams.from_config(scn.vehicle)
    track = make_track(scn.track, speed_mps=scn.vx_mps, mu=params.mu)
    controller = build_controller(
        scn.controller,
        track=track,
        params=model_params(params),
        ts=scn.ts_s,
        mu=params.mu,
        scenario=scn,
    )
    return VcuCore(controller)


def _delay_bound(sampler: DelaySampler) -> float | None:
    """The largest delay ``sampler`` can draw (s), or None when it is unbounded."""
    if isinstance(sampler, NoDelay):
        return 0.0
    if isinstance(sampler, ConstantDelay):
        return sampler.value
    if isinstance(sampler, TraceDelay):
        return float(sampler.values.max())
    return sampler.peak


def counter_window(scn: Scenario, sampler: DelaySampler) -> int:
    """The SBW's alive-counter window W (``sbw.counter_window``, else derived).

    Derived from the delay bound b (the delay peak, plus the reorder extra delay when
    reordering is on): W = min(7, max(2, ceil(b / Ts) + 1)) -- a command can overtake at most
    ceil(b / Ts) earlier ones, so forward jumps and lateness stay within W; W >= 2 lets one
    lost frame pass; an unbounded delay gets the largest unambiguous window, 7.
    """
    if scn.sbw.counter_window is not None:
        return scn.sbw.counter_window
    bound = _delay_bound(sampler)
    if bound is None:
        return COUNTER_MODULO // 2 - 1
    reorder = scn.faults.reorder
    if reorder is not None and reorder.p > 0:
        bound += reorder.extra_delay_s
    return min(COUNTER_MODULO // 2 - 1, max(2, math.ceil(bound / scn.ts_s - 1e-9) + 1))


def resolve_dbc(scn: Scenario, base_dir: Path | None) -> Path:
    """The DBC file of the scenario (``bus.dbc_file``, else the repository's).

    A relative path starts from ``base_dir`` (the scenario's directory; the working
    directory when None); the file must lie inside that directory tree or the repository's
    ``dbc/`` (symlinks followed), and exist.  Raises ConfigError naming the field.
    """
    raw = scn.bus.dbc_file
    if raw is None:
        return DEFAULT_DBC
    base = (base_dir if base_dir is not None else Path.cwd()).resolve()
    path = (base / raw).resolve()
    roots = (base, _REPO_DBC_DIR.resolve())
    if not any(path.is_relative_to(r) for r in roots):
        raise ConfigError(
            f"bus.dbc_file: expected a path inside {roots[0]} or {roots[1]}, got {raw!r}"
        )
    if not path.is_file():
        raise ConfigError(f"bus.dbc_file: expected an existing file, got {raw!r} ({path})")
    return path


def build_codec(scn: Scenario, *, base_dir: Path | None = None) -> Codec:
    """A codec on the scenario's DBC; an unreadable or inconsistent DBC is a ConfigError."""
    path = resolve_dbc(scn, base_dir)
    try:
        return Codec(path)
    except BusError as exc:
        raise ConfigError(f"bus.dbc_file: {exc}") from None


def build_gateway(
    scn: Scenario, *, base_dir: Path | None = None, codec: Codec | None = None
) -> GatewayCore:
    """The gateway core: the delay sampler and its random stream (seeded by the scenario),
    and the fault injector (own stream ``faults``) when the scenario has faults."""
    sampler = make_sampler(scn.delay, ts=scn.ts_s, base_dir=base_dir)
    injector = None
    if scn.faults.active:
        n_bytes, crc_byte = (codec if codec is not None else Codec()).layout("SBW_TargetAngle")
        injector = FaultInjector(
            scn.faults, stream(scn.seed, "faults"), frame_bytes=n_bytes, crc_byte=crc_byte
        )
    return GatewayCore(sampler, stream(scn.seed, "delay"), injector)


def build_sbw(
    scn: Scenario, *, base_dir: Path | None = None
) -> tuple[SbwPlantCore, Track, VehicleParams]:
    """The SBW + plant core, started at the track's start, and the track and parameters.

    The plant is the scenario's ``plant.kind`` (:func:`hilbench.plant.make_plant`); the
    caller owns it (``core.plant.close()`` when done: an FMU holds an instance and files).
    """
    params = VehicleParams.from_config(scn.vehicle)
    track = make_track(scn.track, speed_mps=scn.vx_mps, mu=params.mu)
    sampler = make_sampler(scn.delay, ts=scn.ts_s, base_dir=base_dir)
    x0 = track.x_start
    pose = Pose(x=x0, y=float(track.y(x0)), psi=float(track.heading(x0)), vx=scn.vx_mps)
    plant = make_plant(scn, params, pose, base_dir=base_dir)
    sbw = SbwPlantCore(
        plant,
        SbwMailbox(scn.sbw.policy),
        SbwClock(scn.sbw_cycle_s, scn.sbw.phase_s),
        dt=scn.plant.dt_s,
        counter_window=counter_window(scn, sampler),
        timeout_cycles=scn.sbw.timeout_cycles,
        safe_reaction=scn.sbw.safe_reaction,
    )
    return sbw, track, params


def build_bench(
    scn: Scenario, *, base_dir: Path | None = None, codec: Codec | None = None
) -> Bench:
    """Build the three cores of a scenario (shared by ``hilbench sim`` and the bench nodes).

    Everything a run needs is checked here, before any output is written: the delay
    sampler (trace file), the DBC (``bus.dbc_file``), the controller.
    """
    if codec is None and scn.bus.dbc_file is not None:
        codec = build_codec(scn, base_dir=base_dir)
    sbw, track, params = build_sbw(scn, base_dir=base_dir)
    try:
        check_periods(scn, track)
        vcu = build_vcu(scn)
        gateway = build_gateway(scn, base_dir=base_dir, codec=codec)
    except BaseException:
        sbw.plant.close()
        raise
    return Bench(scenario=scn, track=track, params=params, vcu=vcu, gateway=gateway, sbw=sbw)


def check_periods(scn: Scenario, track: Track) -> int:
    """The run's period count, refused (InputError) beyond ``hilbench.limits.PERIODS``
    before anything is built or written (a speed of 1e-6 km/h asks for 1e11 periods)."""
    n = max_steps(scn, track)
    PERIODS.check(
        n,
        "periods of the run",
        "or set duration_s, raise speed_kmh or ts_s"
        if scn.duration_s is None
        else "or shorten duration_s or raise ts_s",
    )
    return n


def max_steps(scn: Scenario, track: Track) -> int:
    """Periods to run: ``duration_s`` if given, else 1.5x the nominal time to reach x_end."""
    if scn.duration_s is not None:
        return max(1, math.ceil(scn.duration_s / scn.ts_s - 1e-9))
    periods = 1.5 * (track.x_end - track.x_start) / scn.vx_mps / scn.ts_s
    return math.ceil(min(periods, float(2**62)))  # 1e-320 km/h: inf periods, still an int


def simulate(
    scn: Scenario,
    *,
    base_dir: Path | None = None,
    out_dir: Path | None = None,
    include_timing: bool = True,
    progress: Progress | None = None,
    bus_quantisation: bool = False,
    set_by: Mapping[str, object] | None = None,
) -> SimResult:
    """Run the scenario in one process; write the run directory when ``out_dir`` is given.

    ``bus_quantisation`` passes the VCU's measurement and the command through the DBC codec,
    exactly as the bench's frames carry them.  ``set_by`` (the ``--set`` overrides already in
    ``scn``) is echoed in the run's scenario.yaml.  A plant that fails mid-run (PlantError: an
    FMU step error, a NaN output) ends the run: what ran is written, metrics.json says
    ``"complete": false`` with the ``"failure"``, then the PlantError is raised.
    """
    codec = build_codec(scn, base_dir=base_dir) if bus_quantisation or scn.bus.dbc_file else None
    bench = build_bench(scn, base_dir=base_dir, codec=codec)
    quant = BusQuantiser(codec) if bus_quantisation else None
    track, vcu, gw, sbw = bench.track, bench.vcu, bench.gateway, bench.sbw
    n_max = max_steps(scn, track)
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / "scenario.yaml").write_text(
            dump_scenario(scn, overrides=set_by), encoding="utf-8"
        )
    ts = scn.ts_s
    trace_path = None if out_dir is None else out_dir / "trace.csv"
    failure: PlantError | None = None
    with (
        closing(sbw.plant),
        RunRecorder(
            track, bench.params, ts=ts, trace_path=trace_path, include_timing=include_timing
        ) as rec,
    ):
        for k in range(n_max):
            state = sbw.state
            if state.x >= track.x_end:
                break
            cmd, out = vcu.step(state if quant is None else quant.state(state))
            if not sendable(cmd.value):
                cmd = vcu.fallback(cmd)
            if quant is not None:
                cmd = quant.command(cmd)
            decision = gw.decide(cmd)
            for fwd in gw.release_before((k + 1) * ts):
                sbw.receive(
                    fwd.cmd,
                    fwd.release_s,
                    alive=fwd.cmd.seq % COUNTER_MODULO,
                    crc_ok=not fwd.corrupted,
                )
            try:
                events = sbw.advance((k + 1) * ts)
            except PlantError as exc:  # the run ends here; what ran is recorded
                failure = exc
                break
            for ev in events:
                for a in ev.arrivals:
                    vcu.on_arrival(a)
                vcu.on_latch(ev.report)
            rec.add(
                StepRecord(
                    k=k,
                    state=state,
                    cmd=cmd,
                    drawn_delay=decision.delay_s,
                    latches=tuple(latch_info(ev) for ev in events),
                    controller=ControllerInfo(
                        np=out.np,
                        nc=out.nc,
                        delay_bound=out.delay_bound_steps,
                        tau_est=out.delay_estimate_s,
                        failed=out.failed,
                        solve_s=out.solve_s,
                    ),
                )
            )
            if progress is not None:
                progress(k + 1, n_max)
        accumulated = rec.result(controller=controller_label(scn), seed=scn.seed)
        steps = rec.steps
    rej_crc, rej_counter, safe, _ = sbw.fault_state()
    guarded = vcu.controller if isinstance(vcu.controller, GuardedController) else None
    result = build_run_metrics(
        accumulated,
        faults=faults_block(
            injected=gw.injected,
            rejected_crc=rej_crc,
            rejected_counter=rej_counter,
            safe_reactions=safe,
            command_fallbacks=vcu.fallbacks,
            state_holds=vcu.holds,
        ),
        complete=failure is None,
        failure=None if failure is None else str(failure),
        relaxations=int(getattr(vcu.controller, "relaxations", 0)),
        controller_guard=None if guarded is None else guarded.report(),
    ).as_dict()
    if out_dir is not None:
        write_metrics_json(out_dir / "metrics.json", result)
    if failure is not None:
        raise failure
    return SimResult(metrics=result, steps=steps, out_dir=out_dir)


def latch_info(ev: LatchEvent) -> LatchInfo:
    """The recorder's view of one SBW cycle."""
    applied = ev.latch.applied
    return LatchInfo(
        report=ev.report,
        fresh=ev.latch.fresh,
        applied_value=None if applied is None else applied.value,
        overwritten=len(ev.latch.overwritten),
    )
