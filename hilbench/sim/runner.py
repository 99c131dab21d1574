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

from hilbench.control.model import ModelParams
from hilbench.control.registry import make_controller
from hilbench.delay import SbwClock, SbwMailbox, make_sampler
from hilbench.metrics import MetricsAccumulator, write_metrics_json
from hilbench.scenario import Scenario, dump_scenario
from hilbench.sim.cores import GatewayCore, SbwPlantCore, VcuCore
from hilbench.sim.seeds import stream
from hilbench.sim.trace import TraceWriter
from hilbench.track import Track, make_track
from hilbench.vehicle import VehicleParams, VehiclePlant

__all__ = ["Bench", "SimResult", "build_bench", "max_steps", "simulate"]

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


def build_bench(scn: Scenario, *, base_dir: Path | None = None) -> Bench:
    """Build the three cores of a scenario (shared by ``hilbench sim`` and the bench nodes)."""
    params = VehicleParams.from_config(scn.vehicle)
    track = make_track(scn.track, speed_mps=scn.vx_mps, mu=params.mu)
    controller = make_controller(
        scn.controller, track=track, params=model_params(params), ts=scn.ts_s, mu=params.mu
    )
    sampler = make_sampler(scn.delay, ts=scn.ts_s, base_dir=base_dir)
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
    return Bench(
        scenario=scn,
        track=track,
        params=params,
        vcu=VcuCore(controller),
        gateway=GatewayCore(sampler, stream(scn.seed, "delay")),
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
) -> SimResult:
    """Run the scenario in one process; write the run directory when ``out_dir`` is given."""
    bench = build_bench(scn, base_dir=base_dir)
    track, vcu, gw, sbw = bench.track, bench.vcu, bench.gateway, bench.sbw
    metrics = MetricsAccumulator(track, bench.params, ts=scn.ts_s)
    n_max = max_steps(scn, track)
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / "scenario.yaml").write_text(dump_scenario(scn), encoding="utf-8")
    ts = scn.ts_s
    steps = 0
    with TraceWriter(None if out_dir is None else out_dir / "trace.csv") as trace:
        for k in range(n_max):
            state = sbw.state
            if state.x >= track.x_end:
                break
            cmd, out = vcu.step(state)
            release, drawn = gw.on_command(cmd)
            sbw.receive(cmd, release)
            events = sbw.advance((k + 1) * ts)
            metrics.add_sample(state, cmd.value)
            metrics.add_delay(drawn)
            metrics.add_solver(out.solve_s if include_timing else None, out.failed)
            row: dict[str, float | int | bool | None] = {
                "k": k,
                "t": state.t,
                "x": state.x,
                "y": state.y,
                "psi": state.psi,
                "vx": state.vx,
                "vy": state.vy,
                "r": state.r,
                "delta": state.delta,
                "delta_rate": state.delta_rate,
                "ay": state.ay,
                "alpha_f": state.alpha_f,
                "alpha_r": state.alpha_r,
                "y_ref": float(track.y(state.x)),
                "e_y": float(track.y(state.x)) - state.y,
                "cmd": cmd.value,
                "cmd_seq": cmd.seq,
                "drawn_delay": drawn,
                "np": out.np,
                "nc": out.nc,
                "delay_bound": out.delay_bound_steps,
                "tau_est": out.delay_estimate_s,
                "failed": out.failed,
            }
            overwritten = 0
            for ev in events:
                for a in ev.arrivals:
                    vcu.on_arrival(a)
                vcu.on_latch(ev.report)
                overwritten += len(ev.latch.overwritten)
                if ev.latch.fresh and ev.report.sent_s is not None:
                    metrics.add_effective_delay(ev.report.latched_s - ev.report.sent_s)
                if ev.report.latched_s == events[0].report.latched_s:
                    row.update(
                        applied_seq=ev.report.seq,
                        applied_value=(
                            None if ev.latch.applied is None else ev.latch.applied.value
                        ),
                        applied_sent=ev.report.sent_s,
                        applied_arrived=ev.report.arrived_s,
                    )
            metrics.add_overwritten(overwritten)
            row["overwritten"] = overwritten
            trace.row(row)
            steps += 1
            if progress is not None:
                progress(k + 1, n_max)
    result = metrics.result(
        controller=scn.controller.kind, seed=scn.seed, include_timing=include_timing
    )
    result["relaxations"] = vcu.controller.relaxations
    if out_dir is not None:
        write_metrics_json(out_dir / "metrics.json", result)
    return SimResult(metrics=result, steps=steps, out_dir=out_dir)
