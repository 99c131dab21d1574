"""hilbench.report: the paper's figures (matplotlib, Agg) and self-contained HTML reports."""

from hilbench.report.build import (
    build_compare_report,
    build_run_report,
    build_sweep_report,
    build_tune_report,
)
from hilbench.report.html import HtmlReport
from hilbench.report.traces import Trace, load_trace

__all__ = [
    "HtmlReport",
    "Trace",
    "build_compare_report",
    "build_run_report",
    "build_sweep_report",
    "build_tune_report",
    "load_trace",
]
