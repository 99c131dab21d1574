"""Build a run from a scenario: the three cores, the codec, the bench, the period count.

Shared by every mode: ``hilbench sim`` wires the cores directly, the bench nodes wrap the same
objects, the realtime calibration steps them.  Everything a run needs is checked here, before
any output is written (the delay sampler and its trace file, the DBC, the controller, the
period count).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from hilbench.bus.codec import Codec
from hilbench.bus.e2e import COUNTER_MODULO
from hilbench.control.model import ModelParams
from hilbench.control.registry import build_controller
from hilbench.core.cores import GatewayCore, LatchEvent, SbwPlantCore, VcuCore
from hilbench.core.record import LatchInfo
from hilbench.core.seeds import stream
from hilbench.delay import SbwClock, SbwMailbox, make_sampler
from hilbench.delay.distributions import ConstantDelay, DelaySampler, NoDelay, TraceDelay
from hilbench.errors import BusError, ConfigError
from hilbench.faults.inject import FaultInjector
from hilbench.limits import PERIODS
from hilbench.plant import Pose, make_plant
from hilbench.scenario import Scenario
from hilbench.scenario.files import resolve_dbc
from hilbench.track import make_track, shared_track
from hilbench.track.path import Path as TrackPath
from hilbench.vehicle import VehicleParams

__all__ = [
    "Bench",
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
    "model_params",
    "warm_up_vcu",
]


@dataclass
class Bench:
    """Everything one run needs, built from a scenario."""

    scenario: Scenario
    track: TrackPath
    params: VehicleParams
    vcu: VcuCore
    gateway: GatewayCore
    sbw: SbwPlantCore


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
    # a plugin gets a track of its own; the built-in controllers share the run's (read only)
    build_track = make_track if scn.controller.kind == "plugin" else shared_track
    track = build_track(scn.track, speed_mps=scn.vx_mps, mu=params.mu)
    controller = build_controller(
        scn.controller,
        track=track,
        params=model_params(params),
        ts=scn.ts_s,
        mu=params.mu,
        scenario=scn,
    )
    return VcuCore(controller)


def warm_up_vcu(scn: Scenario) -> None:
    """One throwaway controller step, on a VCU core of its own, at the track's start.

    A realtime VCU node calls this before it reports ready: the first step of a fresh process
    pays its one-time costs (lazy imports, first use of the solver and numpy paths; measured in
    the VM: 455 ms against a 47 ms warm worst), and the dilation calibration, when its own
    process is already warm, cannot see them.  The node's own core is not touched.
    """
    from hilbench.vehicle.state import VehicleState

    core = build_vcu(scn)
    track = shared_track(scn.track, speed_mps=scn.vx_mps, mu=scn.vehicle.mu)
    x0, y0, psi0, _ = (float(v[()]) for v in track.evaluate(track.s_start))
    state = VehicleState(
        t=0.0,
        x=x0,
        y=y0,
        psi=psi0,
        vx=scn.vx_mps,
        vy=0.0,
        r=0.0,
        delta=0.0,
    )
    core.step(state)


def warm_up_sbw(scn: Scenario, codec: Codec, *, base_dir: Path | None = None) -> None:
    """Two throwaway periods of an SBW + plant core of its own, and the frames they make.

    A realtime plant node calls this before it reports ready: the first integration of a
    fresh process loads the plant's compiled kernel (numba's cache, ~2 s under load) and the
    first encode warms cantools; after START that was the first period, 225 ms late on
    udp-netns (scenarios/motorway-exit.yaml: 14 plant and 14 VCU deadline misses, a bench
    overrun, a safe reaction and 54 counter rejects from the catch-up).  The node's own core
    is not touched; an FMU plant gets an instance of its own, closed here.
    """
    from hilbench.bus.domain import arrival_to_message, latch_to_messages, state_to_messages

    core, _track, _params = build_sbw(scn, base_dir=base_dir)
    try:
        for k in range(2):
            for m in state_to_messages(core.state, k):
                codec.encode(m)
            for ev in core.advance((k + 1) * scn.ts_s):
                for a in ev.arrivals:
                    codec.encode(arrival_to_message(a))
                for status in latch_to_messages(ev.latch):
                    codec.encode(status)
    finally:
        core.plant.close()


def warm_up_gateway(scn: Scenario, codec: Codec, *, base_dir: Path | None = None) -> None:
    """One throwaway command through a gateway core of its own (delay draw, release,
    forward encode), before a realtime gateway reports ready; its own core is not touched."""
    from hilbench.bus.domain import command_to_message
    from hilbench.delay.types import Command

    core = build_gateway(scn, base_dir=base_dir, codec=codec)
    cmd = Command(seq=0, value=0.0, sent_s=0.0)
    core.decide(cmd)
    frame = codec.encode(command_to_message(cmd))
    for _fwd in core.release_before(1e9):
        codec.forward(frame)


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
    return GatewayCore(sampler, stream(scn.seed, "delay"), build_injector(scn, codec))


def build_injector(scn: Scenario, codec: Codec | None = None) -> FaultInjector | None:
    """The gateway's fault injector (own stream ``faults``; None without faults), on the
    layout of the codec's SBW_TargetAngle."""
    if not scn.faults.active:
        return None
    n_bytes, crc_byte = (codec if codec is not None else Codec()).layout("SBW_TargetAngle")
    return FaultInjector(
        scn.faults, stream(scn.seed, "faults"), frame_bytes=n_bytes, crc_byte=crc_byte
    )


def build_sbw(
    scn: Scenario, *, base_dir: Path | None = None
) -> tuple[SbwPlantCore, TrackPath, VehicleParams]:
    """The SBW + plant core, started at the track's start, and the track and parameters.

    The plant is the scenario's ``plant.kind`` (:func:`hilbench.plant.make_plant`); the
    caller owns it (``core.plant.close()`` when done: an FMU holds an instance and files).
    """
    params = VehicleParams.from_config(scn.vehicle)
    track = shared_track(scn.track, speed_mps=scn.vx_mps, mu=params.mu)
    sampler = make_sampler(scn.delay, ts=scn.ts_s, base_dir=base_dir)
    x0, y0, psi0, _ = (float(v[()]) for v in track.evaluate(track.s_start))
    pose = Pose(x=x0, y=y0, psi=psi0, vx=scn.vx_mps)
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


def check_periods(scn: Scenario, track: TrackPath) -> int:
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


def max_steps(scn: Scenario, track: TrackPath) -> int:
    """Periods to run: ``duration_s`` if given, else 1.5x the nominal time to reach s_end."""
    if scn.duration_s is not None:
        return max(1, math.ceil(scn.duration_s / scn.ts_s - 1e-9))
    periods = 1.5 * (track.s_end - track.s_start) / scn.vx_mps / scn.ts_s
    return math.ceil(min(periods, float(2**62)))  # 1e-320 km/h: inf periods, still an int


def latch_info(ev: LatchEvent) -> LatchInfo:
    """The recorder's view of one SBW cycle."""
    applied = ev.latch.applied
    return LatchInfo(
        report=ev.report,
        fresh=ev.latch.fresh,
        applied_value=None if applied is None else applied.value,
        overwritten=len(ev.latch.overwritten),
    )
