"""``hilbench run``: the three-node bench on a CAN bus."""

from __future__ import annotations

import json
from pathlib import Path

import typer
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

from hilbench.cli.common import JsonOpt, OutOpt, QuietOpt, ScenarioArg, SeedOpt, console, guarded
from hilbench.cli.node import ChannelOpt, InterfaceOpt
from hilbench.cli.sim import metrics_table
from hilbench.nodes import run_bench
from hilbench.scenario import load_scenario

__all__ = ["run"]


@guarded
def run(
    scenario: ScenarioArg,
    *,
    out: OutOpt = None,
    seed: SeedOpt = None,
    interface: InterfaceOpt = "auto",
    channel: ChannelOpt = "vcan0",
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
) -> None:
    """Run SCENARIO on the bench: VCU, gateway and SBW/plant nodes over CAN.

    Writes bus.log (candump -L), trace.csv, metrics.json and scenario.yaml. Without vcan0 the
    bench falls back to python-can's in-process virtual bus and says so.
    """
    overrides: dict[str, object] = {} if seed is None else {"seed": seed}
    scn = load_scenario(scenario, overrides=overrides)
    iface = scn.bus.interface if interface == "auto" else interface
    out_dir = out if out is not None else Path("runs") / f"{scn.name}-run-{scn.seed}"
    show = not (quiet or json_out)
    with Progress(
        TextColumn("[bold]run[/] {task.description}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total} periods"),
        TimeElapsedColumn(),
        console=console,
        disable=not show,
        transient=True,
    ) as bar:
        task = bar.add_task(scn.name, total=None)

        def tick(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total)

        def announce(why: str) -> None:
            if json_out or quiet:
                return
            if why.startswith("socketcan unavailable"):
                console.print(
                    f"[yellow]bus:[/] no usable {channel} here, so the bench runs on "
                    f"python-can's in-process virtual bus ({why})",
                    highlight=False,
                )
            else:
                console.print(f"[green]bus:[/] {why}", highlight=False)

        res = run_bench(
            scn,
            out_dir=out_dir,
            base_dir=scenario.parent,
            interface=iface,
            channel=channel,
            progress=tick,
            announce=announce,
        )
    if json_out:
        typer.echo(json.dumps(res.metrics, sort_keys=True, indent=2))
        return
    if show:
        console.print(
            metrics_table(
                res.metrics, f"{scn.name} ({res.interface} {res.channel}, {scn.clock.mode})"
            )
        )
        console.print(f"run directory: [bold]{out_dir}[/] (bus.log, trace.csv, metrics.json)")
