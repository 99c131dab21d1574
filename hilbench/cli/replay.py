"""``hilbench replay LOG``: decode any candump log of our DBC into trace.csv and metrics.json."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from hilbench.cli.common import ForceOpt, JsonOpt, QuietOpt, console, guarded
from hilbench.cli.outdir import default_out, staged
from hilbench.cli.sim import metrics_table
from hilbench.errors import ConfigError, ScenarioError

__all__ = ["replay"]


@guarded
def replay(
    log: Annotated[
        Path,
        typer.Argument(
            help="candump -L log (bus.log, or candump's own).", metavar="LOG", show_default=False
        ),
    ],
    *,
    scenario: Annotated[
        Path | None,
        typer.Option(
            "--scenario", "-s", help="The run's scenario (default: scenario.yaml beside the log)."
        ),
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option(
            "--out",
            "-o",
            help="Where to write trace.csv and metrics.json (default: beside the log, in replay/).",
        ),
    ] = None,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
    force: ForceOpt = False,
) -> None:
    """Decode LOG into trace.csv and metrics.json, with no simulation re-run.

    The track and vehicle for the metrics come from the scenario; the VCU's own account
    (vcu.csv beside the log, if present) adds the horizon and solver times.
    """
    from hilbench.limits import LOG_MB, open_input
    from hilbench.metrics import write_metrics_json
    from hilbench.nodes.finalize import decode_run
    from hilbench.replay.decode import check_decoded, read_vcu_csv_checked
    from hilbench.scenario import load_scenario

    if not log.exists():
        raise ConfigError(f"{log}: no such file (expected a candump -L log, e.g. RUN/bus.log)")
    if log.is_dir():
        raise ConfigError(f"{log}: expected a candump -L log file, got a directory")
    open_input(log, "candump -L log", LOG_MB).close()
    scn_path = scenario if scenario is not None else log.parent / "scenario.yaml"
    if not scn_path.exists():
        raise ScenarioError(str(scn_path), "", "expected the run's scenario file (give --scenario)")
    scn = load_scenario(scn_path)
    out_dir = out if out is not None else default_out(log.parent / "replay", force=force)
    vcu = log.parent / "vcu.csv"
    has_vcu = vcu.exists()
    if has_vcu:
        read_vcu_csv_checked(vcu)
    with staged(out_dir, force=force, keep=()) as stage:
        result, dec = decode_run(log, scn, out_dir=stage, vcu_csv=vcu if has_vcu else None)
        check_decoded(dec.stats, log, scn.ts_s)
        write_metrics_json(stage / "metrics.json", result)
    if json_out:
        typer.echo(json.dumps(result, sort_keys=True, indent=2))
    elif not quiet:
        console.print(metrics_table(result, f"{scn.name} (replayed from {log.name})"))
        console.print(f"written: [bold]{out_dir}[/] (trace.csv, metrics.json)")
