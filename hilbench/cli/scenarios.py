"""``hilbench scenarios``: list the shipped example scenarios, or copy them to start from."""

from __future__ import annotations

import re
import shutil
from pathlib import Path
from typing import Annotated

import typer

from hilbench.cli.common import guarded
from hilbench.errors import ConfigError

__all__ = ["scenarios"]

_DESCRIPTION = re.compile(r'^description:\s*"?(.*?)"?\s*$', re.MULTILINE)


def _describe(path: Path) -> str:
    """The file's ``description:`` (a sweep: its first comment line); no YAML parse needed."""
    text = path.read_text(encoding="utf-8")
    m = _DESCRIPTION.search(text)
    if m is not None:
        return m.group(1)
    for line in text.splitlines():
        if line.startswith("#"):
            return line.lstrip("# ").strip()
    return ""


@guarded
def scenarios(
    *,
    copy_to: Annotated[
        Path | None,
        typer.Option(
            "--copy",
            metavar="DIR",
            help="Copy every shipped scenario (and sweeps/) into DIR, keeping existing files.",
        ),
    ] = None,
) -> None:
    """List the scenarios hilbench ships (the repository's scenarios/), or copy them.

    A wheel install has them inside the package: `hilbench scenarios --copy my-scenarios`
    gives editable copies, then `hilbench sim my-scenarios/paper-dlc-120.yaml`.
    """
    from hilbench.resources import SCENARIOS_DIR, shipped_scenarios

    files = shipped_scenarios()
    if copy_to is None:
        for path in files:
            rel = path.relative_to(SCENARIOS_DIR).as_posix()
            typer.echo(f"{rel:<28} {_describe(path)}")
        typer.echo(f"(in {SCENARIOS_DIR}; copy them with --copy DIR)")
        return
    copied, kept = 0, 0
    for path in files:
        target = copy_to / path.relative_to(SCENARIOS_DIR)
        if target.exists():
            kept += 1
            continue
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(path, target)
        except OSError as exc:
            raise ConfigError(f"--copy: cannot write {target}: {exc}") from None
        copied += 1
    note = f", {kept} already there (kept)" if kept else ""
    typer.echo(f"copied {copied} scenarios into {copy_to}{note}")
