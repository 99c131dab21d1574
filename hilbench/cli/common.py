"""Shared CLI pieces: options defined once, the error edge, the console.

Startup budget: ``hilbench --version``, ``--help``, ``COMMAND --help`` and shell completion
(which runs the program on every TAB) import ``hilbench.cli.app`` and nothing else.  This
module and every ``hilbench/cli`` module must therefore stay light at import time: typer, rich,
the standard library and ``hilbench.errors`` only.  Anything that pulls numpy, scipy, cantools,
python-can, osqp or pydantic (the scenario model, ``hilbench.bus``, ``hilbench.nodes``,
``hilbench.tools``, ``hilbench.experiments``, ...) is imported inside the command's body.
The few values a command *signature* needs from such a package are mirrored here
(:data:`NODE_ROLES`, :data:`DEFAULT_DBC`, :class:`ExportTarget`); ``tests/cli/test_startup.py``
checks that they equal the originals and that the import stays light.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from enum import StrEnum
from functools import wraps
from pathlib import Path
from typing import Annotated, ParamSpec, TypeVar

import typer
from rich.console import Console
from typer.core import TyperGroup

from hilbench.errors import ConfigError, HilbenchError

__all__ = [
    "DEFAULT_DBC",
    "NODE_ROLES",
    "ExportTarget",
    "ForceOpt",
    "JsonOpt",
    "LightGroup",
    "OutOpt",
    "QuietOpt",
    "ScenarioArg",
    "SeedOpt",
    "console",
    "err_console",
    "guarded",
    "one_line",
]

console = Console()
err_console = Console(stderr=True)

#: Bench node roles, in start order (mirror of ``hilbench.nodes.context.ROLES``).
NODE_ROLES: tuple[str, ...] = ("recorder", "vcu", "gateway", "plant")

#: The bench's CAN database (mirror of ``hilbench.bus.codec.DEFAULT_DBC``; this file is at the
#: same depth, ``hilbench/<pkg>/<module>.py``).
DEFAULT_DBC = Path(__file__).resolve().parents[2] / "dbc" / "hilbench.dbc"


class ExportTarget(StrEnum):
    """``hilbench export --to`` choices (the values of ``hilbench.tools.export.ExportFormat``,
    which lives beside cantools and numpy; the command converts by value)."""

    BLF = "blf"
    ASC = "asc"
    CSV = "csv"
    MF4 = "mf4"

    @property
    def binary(self) -> bool:
        """True for formats that cannot go to a text stream (stdout)."""
        return self in (ExportTarget.BLF, ExportTarget.MF4)


class LightGroup(TyperGroup):
    """A typer group whose ``COMMAND --help`` does not import pydantic (~150 ms).

    typer 0.29 coerces every processed parameter through a pydantic ``TypeAdapter`` unless it
    is a ``bool`` whose value already is a bool; the group's own ``--help``,
    ``--install-completion`` and ``--show-completion`` flags default to ``None``, so
    ``hilbench export --help`` built a pydantic adapter just to pass ``None`` through.  Here a
    flag with no default gets ``False`` (what click itself uses; every callback tests the value
    for truth, and the help text shows no default for these flags), so the group parses its
    flags without pydantic.  Commands still coerce their own values with pydantic.
    """

    def parse_args(self, ctx: typer.Context, args: list[str]) -> list[str]:  # type: ignore[override]
        for param in self.get_params(ctx):
            if getattr(param, "is_flag", False) and param.default is None:
                param.default = False
        return super().parse_args(ctx, args)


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
ForceOpt = Annotated[
    bool,
    typer.Option("--force", help="Replace the output directory when it holds an earlier run."),
]


#: Exit codes of every command (docs/faults.md, "Exit codes").
EXIT_INPUT = 2
"""Anything the user gave is wrong: an argument, a scenario, a log, a DBC, a trace, a
checkpoint, an output path, an input beyond a bound (ConfigError and its children)."""
EXIT_ENVIRONMENT = 1
"""The environment failed: no CAN in the kernel, a node died, a full disk (any other
HilbenchError, or an OSError nobody turned into one)."""
EXIT_INTERRUPTED = 130
"""Ctrl-C."""


def one_line(exc: BaseException) -> str:
    """The exception's message on one line (newlines and runs of spaces collapsed)."""
    text = " ".join(str(exc).split())
    return text or type(exc).__name__


def _os_message(exc: OSError) -> str:
    what = exc.strerror or one_line(exc)
    name = exc.filename if exc.filename is not None else None
    return f"{name}: {what}" if name is not None else what


def guarded(fn: Callable[P, R]) -> Callable[P, R]:
    """The one error edge of every command: one line on stderr and the exit code of the rule
    (2 user's fault, 1 environment, 130 Ctrl-C); never a traceback for these."""

    @wraps(fn)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
        try:
            return fn(*args, **kwargs)
        except ConfigError as exc:
            _say(one_line(exc))
            raise typer.Exit(EXIT_INPUT) from None
        except HilbenchError as exc:
            _say(one_line(exc))
            raise typer.Exit(EXIT_ENVIRONMENT) from None
        except MemoryError:
            _say("out of memory")
            raise typer.Exit(EXIT_ENVIRONMENT) from None
        except OSError as exc:
            _say(_os_message(exc))
            raise typer.Exit(EXIT_ENVIRONMENT) from None
        except KeyboardInterrupt:
            err_console.print("[yellow]interrupted[/]")
            sys.exit(EXIT_INTERRUPTED)

    return wrapper


def _say(text: str) -> None:
    from rich.markup import escape

    err_console.print(f"[bold red]error:[/] {escape(text)}", highlight=False, soft_wrap=True)
