"""``hilbench sweep``: a parameter study from a sweep YAML file (docs/experiments.md)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from hilbench.cli.common import (
    ForceOpt,
    QuietOpt,
    SetOpt,
    build_report,
    console,
    guarded,
    out_help,
    parse_sets,
)
from hilbench.cli.compare import ExecutorOpt, SvgOpt, WorkersOpt, run_progress
from hilbench.cli.outdir import default_out, run_name, staged
from hilbench.errors import ConfigError

if TYPE_CHECKING:
    from rich.table import Table

    from hilbench.experiments.sweep import SweepResult
    from hilbench.experiments.tasks import RunRecord

__all__ = ["sweep", "sweep_table", "sweep_tsv"]

_SHOWN = (
    ("tracking_mean_m", "tracking mean [m]"),
    ("tracking_peak_m", "tracking peak [m]"),
    ("yaw_rate_mean_rad_s", "yaw-rate mean [rad/s]"),
    ("sideslip_mean_rad", "sideslip mean [rad]"),
    ("solver_p50_ms", "solver p50 [ms]"),
)


def sweep_table(res: SweepResult) -> Table:
    """One row per run: the swept values and the key metrics."""
    from rich.table import Table

    from hilbench.experiments.results import key_metrics

    t = Table(title=f"sweep {res.sweep}", header_style="bold")
    t.add_column("run", justify="right")
    t.add_column("seed", justify="right")
    for p in res.params:
        t.add_column(p, justify="right")
    for _, label in _SHOWN:
        t.add_column(label, justify="right")
    for r in res.runs:
        m = r["metrics"]
        km = key_metrics(m) if isinstance(m, dict) else {}
        vals = [km.get(c) for c, _ in _SHOWN]
        t.add_row(
            str(r["index"]),
            str(r["seed"]),
            *(f"{r.get(p)}" for p in res.params),
            *("" if v is None else f"{v:.4g}" for v in vals),
        )
    return t


def sweep_tsv(res: SweepResult) -> str:
    """The same rows as :func:`sweep_table`, tab-separated with full values (for a pipe or a
    file: a rich table there is cut to 80 columns and its cells to ``0.0038…``)."""
    from hilbench.experiments.results import key_metrics

    head = ["run", "seed", *res.params, *(label for _, label in _SHOWN)]
    lines = ["\t".join(head)]
    for r in res.runs:
        m = r["metrics"]
        km = key_metrics(m) if isinstance(m, dict) else {}
        vals = [km.get(c) for c, _ in _SHOWN]
        cells = [str(r["index"]), str(r["seed"]), *(f"{r.get(p)}" for p in res.params)]
        cells += ["" if v is None else repr(v) for v in vals]
        lines.append("\t".join(cells))
    return "\n".join(lines)


@guarded
def sweep(
    sweep_file: Annotated[
        Path, typer.Argument(help="Sweep YAML file.", metavar="SWEEP_FILE", show_default=False)
    ],
    *,
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help=out_help("runs/sweep-<name>"))
    ] = None,
    set_: SetOpt = None,
    workers: WorkersOpt = None,
    executor: ExecutorOpt = "local",
    traces: Annotated[
        bool,
        typer.Option("--traces/--no-traces", help="Keep every run's directory (trace.csv)."),
    ] = True,
    svg: SvgOpt = True,
    quiet: QuietOpt = False,
    force: ForceOpt = False,
) -> None:
    """Run every point of SWEEP.yaml; write results.json/.csv (one row per run) and a report."""
    from hilbench.experiments.executors import make_executor
    from hilbench.experiments.sweep import expand_sweep, load_sweep, run_sweep
    from hilbench.experiments.tasks import run_sim_task
    from hilbench.scenario.load import format_override

    spec = load_sweep(sweep_file)
    sets = parse_sets(set_)
    if sets:
        swept = {*spec.swept(), *spec.link}
        for path in sets:
            if path in swept:
                raise ConfigError(f"--set {path}: {sweep_file} sweeps it")
        spec = spec.model_copy(update={"overrides": {**spec.overrides, **sets}})
    name = spec.name or sweep_file.stem
    base = Path("runs") / f"sweep-{run_name(name)}"
    out_dir = out if out is not None else default_out(base, force=force)
    with staged(out_dir, force=force, keep=("results.json",)) as stage:
        runs = expand_sweep(spec, sweep_file, runs_dir=(stage / "runs") if traces else None)
        with make_executor(executor, workers) as ex:
            if not quiet:
                console.print(f"{len(runs)} runs on {ex.name} -> {out_dir}")
            with run_progress(quiet, "sweep") as bar:
                tid = bar.add_task("runs", total=len(runs))

                def tick(_: RunRecord) -> None:
                    bar.advance(tid)

                res = run_sweep(
                    spec,
                    sweep_file,
                    runs,
                    out_dir=stage,
                    executor=ex,
                    run_fn=run_sim_task,
                    on_record=tick,
                    sets=[format_override(k, v) for k, v in sets.items()],
                )
        from hilbench.experiments.results import load_results

        built = build_report(
            "sweep",
            load_results(stage / "results.json"),
            stage,
            formats=("png", "svg") if svg else ("png",),
        )
    report = None if built is None else out_dir / built.relative_to(stage)
    if not quiet:
        if console.is_terminal:
            console.print(sweep_table(res))
        else:
            typer.echo(sweep_tsv(res))
    console.print(f"results: [bold]{out_dir / 'results.csv'}[/], {out_dir / 'results.json'}")
    if report is not None:
        console.print(f"report: [bold]{report}[/]")
