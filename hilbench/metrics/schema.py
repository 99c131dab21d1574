"""The JSON schema of metrics.json (:class:`~hilbench.metrics.model.RunMetrics`), printed by
``hilbench schema --metrics`` in the form of the scenario's (:mod:`hilbench.scenario.schema`)."""

from __future__ import annotations

from typing import Any

from hilbench.metrics.model import RunMetrics
from hilbench.scenario.schema import json_schema, schema_text

__all__ = ["metrics_json_schema", "metrics_schema_text"]


def metrics_json_schema() -> dict[str, Any]:
    """The JSON schema of metrics.json (:class:`~hilbench.metrics.model.RunMetrics`)."""
    return json_schema(RunMetrics, "hilbench metrics")


def metrics_schema_text() -> str:
    """:func:`metrics_json_schema` as JSON text (sorted keys, indent 2, trailing newline)."""
    return schema_text(metrics_json_schema())
