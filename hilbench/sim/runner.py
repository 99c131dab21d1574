"""The deterministic in-process simulation: the three cores wired directly, no bus.

The order of one period k mirrors the lockstep bench exactly: the plant publishes the state at
t_k; the VCU computes and sends its command (with the feedback of every SBW cycle before t_k);
the gateway draws the delay; the SBW latches at each of its cycle starts in [t_k, t_k+1) and the
plant integrates in between.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from hilbench.bus.quantise import BusQuantiser
from hilbench.control.model import ModelParams
from hilbench.control.registry import make_controller
from hilbench.delay import SbwClock, SbwMailbox, make_sampler
from hilbench.metrics import write_metrics_json
from hilbench.scenario import Scenario, dump_scenario
from hilbench.sim.cores import GatewayCore, LatchEvent, SbwPlantCore, VcuCore
from hilbench.sim.record import ControllerInfo, LatchInfo, RunRecorder, StepRecord
from hilbench.sim.seeds import stream
from hilbench.track import Track, make_track
from hilbench.vehicle import VehicleParams, VehiclePlant

__all__ = [
    "Bench",
    "SimResult",
    "build_bench",
    "build_gateway",
    "build_sbw",
    "build_vcu",
    "latch_info",
    "max_steps",
    "simulate",
]

Progress = Callable[[int, int], None]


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


def build_vcu(scn: Scenario) -> VcuCore:
    """The VCU core: the scenario's controller on the scenario's track."""
    params = VehicleParams.from_config(scn.vehicle)
    track = make_track(scn.track, speed_mps=scn.vx_mps, mu=params.mu)
    controller = make_controller(
        scn.controller, track=track, params=model_params(params), ts=scn.ts_s, mu=params.mu
    )
    return VcuCore(controller)


def build_gateway(scn: Scenario, *, base_dir: Path | None = None) -> GatewayCore:
    """The gateway core: the delay sampler and its random stream (seeded by the scenario)."""
    sampler = make_sampler(scn.delay, ts=scn.ts_s, base_dir=base_dir)
    return GatewayCore(sampler, stream(scn.seed, "delay"))


def build_sbw(scn: Scenario) -> tuple[SbwPlantCore, Track, VehicleParams]:
    """The SBW + plant core, started at the track's start, and the track and parameters."""
    params = VehicleParams.from_config(scn.vehicle)
    track = make_track(scn.track, speed_mps=scn.vx_mps, mu=params.mu)
    plant = VehiclePlant(params, dt=scn.plant.dt_s, vx_target=scn.vx_mps)
    plant.reset(
        x=track.x_start, y=float(track.y(track.x_start)), psi=float(track.heading(track.x_start))
    )
    sbw = SbwPlantCore(
        plant,
        SbwMailbox(scn.sbw.policy),
        SbwClock(scn.sbw_cycle_s, scn.sbw.phase_s),
        dt=scn.plant.dt_s,
    )
    return sbw, track, params


def build_bench(scn: Scenario, *, base_dir: Path | None = None) -> Bench:
    """Build the three cores of a scenario (shared by ``hilbench sim`` and the bench nodes)."""
    sbw, track, params = build_sbw(scn)
    return Bench(
        scenario=scn,
        track=track,
        params=params,
        vcu=build_vcu(scn),
        gateway=build_gateway(scn, base_dir=base_dir),
        sbw=sbw,
    )


def max_steps(scn: Scenario, track: Track) -> int:
    """Periods to run: ``duration_s`` if given, else 1.5x the nominal time to reach x_end."""
    if scn.duration_s is not None:
        return max(1, math.ceil(scn.duration_s / scn.ts_s - 1e-9))
    return math.ceil(1.5 * (track.x_end - track.x_start) / scn.vx_mps / scn.ts_s)


def simulate(
    scn: Scenario,
    *,
    base_dir: Path | None = None,
    out_dir: Path | None = None,
    include_timing: bool = True,
    progress: Progress | None = None,
    bus_quantisation: bool = False,
) -> SimResult:
    """Run the scenario in one process; write the run directory when ``out_dir`` is given.

    ``bus_quantisation`` passes the VCU's measurement and the command through the DBC codec,
    exactly as the bench's frames carry them.
    """
    bench = build_bench(scn, base_dir=base_dir)
    quant = BusQuantiser() if bus_quantisation else None
    track, vcu, gw, sbw = bench.track, bench.vcu, bench.gateway, bench.sbw
    n_max = max_steps(scn, track)
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / "scenario.yaml").write_text(dump_scenario(scn), encoding="utf-8")
    ts = scn.ts_s
    trace_path = None if out_dir is None else out_dir / "trace.csv"
    with RunRecorder(
        track, bench.params, ts=ts, trace_path=trace_path, include_timing=include_timing
    ) as rec:
        for k in range(n_max):
            state = sbw.state
            if state.x >= track.x_end:
                break
            if quant is None:
                cmd, out = vcu.step(state)
            else:
                cmd, out = vcu.step(quant.state(state))
                cmd = quant.command(cmd)
            release, drawn = gw.on_command(cmd)
            sbw.receive(cmd, release)
            events = sbw.advance((k + 1) * ts)
            for ev in events:
                for a in ev.arrivals:
                    vcu.on_arrival(a)
                vcu.on_latch(ev.report)
            rec.add(
                StepRecord(
                    k=k,
                    state=state,
                    cmd=cmd,
                    drawn_delay=drawn,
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
        result = rec.result(controller=scn.controller.kind, seed=scn.seed)
        steps = rec.steps
    result["relaxations"] = vcu.controller.relaxations
    if out_dir is not None:
        write_metrics_json(out_dir / "metrics.json", result)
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
