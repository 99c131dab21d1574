"""hilbench.metrics: streaming, memory-flat run metrics (docs/metrics.md)."""

from hilbench.metrics.accumulator import MetricsAccumulator, SteadyStateModel
from hilbench.metrics.model import RunMetrics, build_run_metrics
from hilbench.metrics.output import (
    SIGNIFICANT_DIGITS,
    metrics_json,
    round_floats,
    write_metrics_json,
)
from hilbench.metrics.sketch import CompensatedSum, QuantileSketch
from hilbench.metrics.stats import RunningStats

__all__ = [
    "SIGNIFICANT_DIGITS",
    "CompensatedSum",
    "MetricsAccumulator",
    "QuantileSketch",
    "RunMetrics",
    "RunningStats",
    "SteadyStateModel",
    "build_run_metrics",
    "metrics_json",
    "round_floats",
    "write_metrics_json",
]
