"""``hilbench run``: the three-node bench on a CAN bus."""

from __future__ import annotations

import json
from functools import partial
from pathlib import Path
from typing import Annotated

import typer

from hilbench.cli.common import (
    ForceOpt,
    JsonOpt,
    OutOpt,
    QuietOpt,
    ScenarioArg,
    SeedOpt,
    SetOpt,
    console,
    guarded,
    parse_sets,
    seed_and_sets,
)
from hilbench.cli.live import live_view
from hilbench.cli.node import ChannelOpt, InterfaceOpt, check_channel
from hilbench.cli.outdir import default_out, run_name, staged
from hilbench.cli.sim import metrics_table

__all__ = ["run"]


@guarded
def run(
    scenario: ScenarioArg,
    *,
    out: OutOpt = None,
    seed: SeedOpt = None,
    set_: SetOpt = None,
    interface: InterfaceOpt = "auto",
    channel: ChannelOpt = "vcan0",
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
    force: ForceOpt = False,
    ready_timeout: Annotated[
        float,
        typer.Option(
            "--ready-timeout",
            metavar="SECONDS",
            min=1.0,
            help="Longest the nodes may take to start while they make progress (a node "
            "whose CPU time stands still for 30 s fails at once).",
        ),
    ] = 600.0,
) -> None:
    """Run SCENARIO on the bench: VCU, gateway and SBW/plant nodes over CAN.

    Writes bus.log (candump -L), trace.csv, metrics.json and scenario.yaml. Without vcan0 the
    bench falls back to python-can's in-process virtual bus and says so.  On a terminal a live
    view (simulated time, speed, lateral error, delays, latch overwrites, frame rates, deadline
    misses, solver time) is redrawn 4 times a second; --quiet and --json show none.
    """
    from hilbench.nodes import resolve_interface, run_bench
    from hilbench.nodes.launcher import preflight
    from hilbench.scenario import load_scenario
    from hilbench.sim.runner import build_codec
    from hilbench.tools.live import LiveMonitor

    check_channel(channel)
    sets = parse_sets(set_)
    scn = load_scenario(scenario, overrides=seed_and_sets(seed, sets))
    iface = scn.bus.interface if interface == "auto" else interface
    out_dir = (
        out
        if out is not None
        else default_out(Path("runs") / f"{run_name(scn.name)}-run-{scn.seed}", force=force)
    )
    show = not (quiet or json_out)

    def announce(why: str) -> None:
        if not show:
            return
        if why.startswith("clock."):
            console.print(f"[green]clock:[/] {why}", highlight=False)
        elif why.startswith("socketcan unavailable"):
            console.print(
                f"[yellow]bus:[/] no usable {channel} here, so the bench runs on "
                f"python-can's in-process virtual bus ({why})",
                highlight=False,
            )
        else:
            console.print(f"[green]bus:[/] {why}", highlight=False)

    iface = resolve_interface(iface, channel, announce)
    base_dir = scenario.parent
    preflight(scn, iface, channel, base_dir)
    with staged(out_dir, force=force, in_place=True) as stage:  # watch follows its bus.log
        bench = partial(
            run_bench,
            scn,
            out_dir=stage,
            base_dir=base_dir,
            interface=iface,
            channel=channel,
            set_by=sets,
            ready_timeout_s=ready_timeout,
        )
        if not show:
            res = bench(announce=announce)
        else:
            monitor = LiveMonitor(stage, scn, build_codec(scn, base_dir=base_dir))
            with live_view(
                console, monitor, monitor.expected_periods, interface=iface, deferred=True
            ) as view:
                res = bench(announce=announce, progress=view.progress, sidecar=view.sidecar)
    if json_out:
        typer.echo(json.dumps(res.metrics, sort_keys=True, indent=2))
        return
    if show:
        console.print(
            metrics_table(
                res.metrics, f"{scn.name} ({res.interface} {res.channel}, {scn.clock.mode})"
            )
        )
        rt = res.metrics.get("realtime")
        if isinstance(rt, dict):
            console.print(realtime_line(rt), highlight=False)
        console.print(f"run directory: [bold]{out_dir}[/] (bus.log, trace.csv, metrics.json)")


def realtime_line(rt: dict[str, object]) -> str:
    """One line on a realtime run's deadline misses and who caused them (metrics.json)."""
    verdict = str(rt.get("verdict"))
    style = "green" if verdict == "clean" else "red" if verdict.startswith("bench") else "yellow"
    probe = rt.get("probe")
    worst = 0.0
    if isinstance(probe, dict) and isinstance(probe.get("cpus"), dict):
        for cpu in probe["cpus"].values():
            if isinstance(cpu, dict):
                worst = max(worst, float(cpu.get("max_gap_ms") or 0.0))
    return (
        f"[{style}]realtime: {verdict}[/] (dilation {rt.get('dilation')}; longest host "
        f"stall the probe saw {worst:.1f} ms; metrics.json 'realtime' attributes every miss)"
    )
