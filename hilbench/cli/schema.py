"""``hilbench schema``: the JSON schema of a scenario file (``--metrics``: of metrics.json)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from hilbench.cli.common import guarded
from hilbench.errors import ConfigError

__all__ = ["schema"]

SchemaOutOpt = Annotated[
    Path | None, typer.Option("--out", "-o", help="Write to this file instead of stdout.")
]
MetricsOpt = Annotated[
    bool, typer.Option("--metrics", help="The schema of metrics.json instead of a scenario's.")
]


@guarded
def schema(*, out: SchemaOutOpt = None, metrics: MetricsOpt = False) -> None:
    """Print the JSON schema of the scenario model (sorted keys; for editors and CI checks)."""
    if metrics:  # hilbench.metrics loads numpy: only when asked
        from hilbench.metrics.schema import metrics_schema_text

        text = metrics_schema_text()
    else:
        from hilbench.scenario.schema import scenario_schema_text

        text = scenario_schema_text()
    if out is None or str(out) == "-":
        typer.echo(text, nl=False)
        return
    try:
        out.write_text(text, encoding="utf-8", newline="\n")
    except OSError as exc:
        raise ConfigError(f"{out}: cannot write: {exc}") from exc
