"""Shared CLI pieces: options defined once, the error edge, the console."""

from __future__ import annotations

import sys
from collections.abc import Callable
from functools import wraps
from pathlib import Path
from typing import Annotated, ParamSpec, TypeVar

import typer
from rich.console import Console

from hilbench.errors import ConfigError, HilbenchError

__all__ = [
    "JsonOpt",
    "OutOpt",
    "QuietOpt",
    "ScenarioArg",
    "SeedOpt",
    "console",
    "err_console",
    "guarded",
]

console = Console()
err_console = Console(stderr=True)

P = ParamSpec("P")
R = TypeVar("R")

ScenarioArg = Annotated[
    Path, typer.Argument(help="Scenario YAML file.", show_default=False, metavar="SCENARIO")
]
OutOpt = Annotated[
    Path | None, typer.Option("--out", "-o", help="Run directory (default: runs/<name>-<seed>).")
]
SeedOpt = Annotated[int | None, typer.Option("--seed", help="Override the scenario's seed.")]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print metrics.json to stdout instead.")]
QuietOpt = Annotated[bool, typer.Option("--quiet", "-q", help="No progress or tables.")]


def guarded(fn: Callable[P, R]) -> Callable[P, R]:
    """Turn hilbench errors into one clear line on stderr and an exit code (2: bad input)."""

    @wraps(fn)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
        try:
            return fn(*args, **kwargs)
        except ConfigError as exc:
            err_console.print(f"[bold red]error:[/] {exc}", highlight=False, soft_wrap=True)
            raise typer.Exit(2) from None
        except HilbenchError as exc:
            err_console.print(f"[bold red]error:[/] {exc}", highlight=False, soft_wrap=True)
            raise typer.Exit(1) from None
        except KeyboardInterrupt:
            err_console.print("[yellow]interrupted[/]")
            sys.exit(130)

    return wrapper
