"""``hilbench report``: the self-contained HTML report of a run, comparison, sweep or tune."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from hilbench.cli.common import build_report, console, guarded
from hilbench.cli.compare import SvgOpt
from hilbench.errors import ConfigError

__all__ = ["report"]


@guarded
def report(
    run_dir: Annotated[
        Path,
        typer.Argument(
            help="A run directory (hilbench sim) or a compare / sweep / tune output directory.",
            metavar="RUN_DIR",
            show_default=False,
        ),
    ],
    *,
    svg: SvgOpt = True,
) -> None:
    """Write RUN_DIR/report.html (figures embedded; also saved under RUN_DIR/figures/)."""
    from hilbench.experiments.results import load_results

    if not run_dir.is_dir():
        raise ConfigError(f"{run_dir}: no such run directory")
    formats = ("png", "svg") if svg else ("png",)
    if (run_dir / "results.json").is_file():
        doc = load_results(run_dir / "results.json")
        kind = doc.get("kind")
        if kind == "hilbench.compare":
            path = build_report("compare", doc, run_dir, formats=formats)
        elif kind == "hilbench.sweep":
            path = build_report("sweep", doc, run_dir, formats=formats)
        else:
            raise ConfigError(f"{run_dir}/results.json: unknown kind {kind!r}")
    elif (run_dir / "tune.json").is_file():
        doc = json.loads((run_dir / "tune.json").read_text(encoding="utf-8"))
        path = build_report("tune", doc, run_dir, formats=formats)
    else:
        path = build_report("run", run_dir, formats=formats)
    if path is None:
        raise typer.Exit(1)
    console.print(f"report: [bold]{path}[/]")
