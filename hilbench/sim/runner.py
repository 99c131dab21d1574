"""The deterministic in-process simulation: the three cores wired directly, no bus.

The order of one period k mirrors the lockstep bench exactly: the plant publishes the state at
t_k; the VCU computes and sends its command (with the feedback of every SBW cycle before t_k);
the gateway draws the delay and the faults and releases every frame due before t_k+1, which
the SBW checks (CRC, alive counter) on arrival; the SBW latches at each of its cycle starts in
[t_k, t_k+1) and the plant integrates in between.  A corrupted frame is modelled as what the
SBW sees of it: a frame whose CRC fails (the gateway only draws bit patterns the CRC detects).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from contextlib import closing
from dataclasses import dataclass, field
from pathlib import Path

from hilbench.bus.e2e import COUNTER_MODULO
from hilbench.bus.quantise import BusQuantiser
from hilbench.control.plugin import GuardedController, PluginExitError
from hilbench.core.build import (
    build_bench,
    build_codec,
    controller_label,
    latch_info,
    max_steps,
)
from hilbench.core.cores import sendable
from hilbench.core.record import ControllerInfo, RunRecorder, StepRecord, faults_block
from hilbench.core.timed import TimedBench, build_network
from hilbench.core.watchdog import StepWatchdog
from hilbench.metrics import build_run_metrics, write_metrics_json
from hilbench.metrics.horizon import horizon_summary
from hilbench.network.plan import check_network
from hilbench.network.types import RestbusSource
from hilbench.plant import PlantError
from hilbench.scenario import Scenario, dump_scenario
from hilbench.track import make_track
from hilbench.track.projection import RunProgress
from hilbench.vehicle import VehicleParams

__all__ = ["SimResult", "simulate", "write_unstarted"]

Progress = Callable[[int, int], None]


@dataclass(frozen=True)
class SimResult:
    metrics: dict[str, object]
    steps: int
    out_dir: Path | None
    horizon: dict[str, float] = field(default_factory=dict)
    """``np_mean``, ``np_max``, ``nc_mean`` over the run's periods, kept in memory: the same
    numbers :func:`hilbench.experiments.tasks.horizon_stats` reads from trace.csv, without
    writing one (what tune's ``--time np`` needs of a run)."""


def simulate(
    scn: Scenario,
    *,
    base_dir: Path | None = None,
    out_dir: Path | None = None,
    include_timing: bool = True,
    progress: Progress | None = None,
    bus_quantisation: bool = False,
    set_by: Mapping[str, object] | None = None,
    restbus: Sequence[RestbusSource] | None = None,
) -> SimResult:
    """Run the scenario in one process; write the run directory when ``out_dir`` is given.

    ``bus_quantisation`` passes the VCU's measurement and the command through the DBC codec,
    exactly as the bench's frames carry them.  ``set_by`` (the ``--set`` overrides already in
    ``scn``) is echoed in the run's scenario.yaml.  A plant that fails mid-run (PlantError: an
    FMU step error, a NaN output) ends the run: what ran is written, metrics.json says
    ``"complete": false`` with the ``"failure"``, then the PlantError is raised.  A plugin
    that exits (PluginExitError: ``sys.exit`` in its import, factory or step) ends the run the
    same way, also before the first period (a run directory of zero periods).

    With ``bus.timing`` the bench's frames cross a bus with timing of its own
    (:mod:`hilbench.core.timed`, docs/network.md) beside ``restbus`` (default: the sources of
    the scenario's ``bus.restbus``), and metrics.json gets its ``network`` block.
    """
    timing_on = scn.bus.timing is not None
    needs_codec = bus_quantisation or scn.bus.dbc_file or timing_on
    codec = build_codec(scn, base_dir=base_dir) if needs_codec else None
    net = None
    if codec is not None and timing_on:
        sources = restbus if restbus is not None else check_network(scn, base_dir)
        net = build_network(scn, codec, sources, base_dir=base_dir)
    try:
        bench = build_bench(scn, base_dir=base_dir, codec=codec)
    except PluginExitError as exc:  # a plugin's exit before the first period: a failed run
        write_unstarted(scn, exc, out_dir, set_by)
        raise
    timed = None if net is None else TimedBench(net, bench.vcu, bench.gateway, bench.sbw)
    advance = bench.sbw.advance if timed is None else timed.advance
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
    failure: PlantError | PluginExitError | None = None
    plugin = scn.controller.kind == "plugin"
    watchdog = StepWatchdog(scn.controller.guard.hang_s if plugin else None)
    with (
        closing(watchdog),
        closing(sbw.plant),
        RunRecorder(
            track, bench.params, ts=ts, trace_path=trace_path, include_timing=include_timing
        ) as rec,
    ):
        progress_on_path = RunProgress(track)
        nps: list[float] = []
        ncs: list[float] = []
        for k in range(n_max):
            state = sbw.state
            if progress_on_path.reached(state.x, state.y):
                break
            if timed is not None:
                timed.begin(k, k * ts, (k + 1) * ts)
            try:
                with watchdog.step(k):
                    cmd, out = vcu.step(state if quant is None else quant.state(state))
            except PluginExitError as exc:  # the run ends here; what ran is recorded
                failure = exc
                break
            if not sendable(cmd.value):
                cmd = vcu.fallback(cmd)
            if quant is not None:
                cmd = quant.command(cmd)
            if timed is None:
                drawn: float | None = gw.decide(cmd).delay_s
                for fwd in gw.release_before((k + 1) * ts):
                    sbw.receive(
                        fwd.cmd,
                        fwd.release_s,
                        alive=fwd.cmd.seq % COUNTER_MODULO,
                        crc_ok=not fwd.corrupted,
                    )
            else:
                timed.command(k, cmd, k * ts)
            try:
                events = advance((k + 1) * ts)
            except PlantError as exc:  # the run ends here; what ran is recorded
                failure = exc
                break
            if timed is None:
                for ev in events:
                    for a in ev.arrivals:
                        vcu.on_arrival(a)
                    vcu.on_latch(ev.report)
            else:  # the reports reach the VCU over the bus; the gateway drew on arrival
                drawn = timed.take_drawn(cmd.seq)
            rec.add(
                StepRecord(
                    k=k,
                    state=state,
                    cmd=cmd,
                    drawn_delay=drawn,
                    latches=tuple(latch_info(ev) for ev in events),
                    frenet=progress_on_path.last,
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
            if out.np is not None:
                nps.append(float(out.np))
            if out.nc is not None:
                ncs.append(float(out.nc))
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
        network=None if net is None else net.summary(),
    ).as_dict()
    if out_dir is not None:
        write_metrics_json(out_dir / "metrics.json", result)
    if failure is not None:
        raise failure
    return SimResult(
        metrics=result, steps=steps, out_dir=out_dir, horizon=horizon_summary(nps, ncs)
    )


def write_unstarted(
    scn: Scenario, exc: Exception, out_dir: Path | None, set_by: Mapping[str, object] | None
) -> None:
    """The run directory of a run that failed before its first period: scenario.yaml and a
    metrics.json of zero samples with ``"complete": false`` and the failure."""
    if out_dir is None:
        return
    params = VehicleParams.from_config(scn.vehicle)
    track = make_track(scn.track, speed_mps=scn.vx_mps, mu=params.mu)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "scenario.yaml").write_text(dump_scenario(scn, overrides=set_by), encoding="utf-8")
    with RunRecorder(track, params, ts=scn.ts_s, trace_path=out_dir / "trace.csv") as rec:
        accumulated = rec.result(controller=controller_label(scn), seed=scn.seed)
    result = build_run_metrics(
        accumulated,
        faults=faults_block(
            injected={},
            rejected_crc=0,
            rejected_counter=0,
            safe_reactions=0,
            command_fallbacks=0,
            state_holds=0,
        ),
        complete=False,
        failure=str(exc),
    ).as_dict()
    write_metrics_json(out_dir / "metrics.json", result)
