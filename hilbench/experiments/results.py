"""Result files of an experiment: ``results.json``, ``results.csv`` and ``results.md``.

* ``results.json``: ``{"kind", "meta", "runs": [{labels..., "metrics": {...}}], "table"}``:
  every run's full metrics (the content of its ``metrics.json``) plus the aggregated table,
  floats rounded to 10 significant digits, keys sorted (as ``metrics.json``).
* ``results.csv``: one row per run: its labels, then :data:`KEY_COLUMNS` (units in the names).
* ``results.md``: the comparison table as Markdown (what ``hilbench compare`` prints).
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

from hilbench.experiments.stats import COMPARE_METRICS, CompareMetric, metric_value
from hilbench.metrics import round_floats

__all__ = [
    "KEY_COLUMNS",
    "format_interval",
    "format_pct",
    "key_metrics",
    "load_results",
    "markdown_table",
    "pct_significance",
    "write_csv",
    "write_json",
]

#: (column, metrics group, stat) of the per-run CSV; a group of "" means a top-level key.
KEY_COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("tracking_mean_m", "tracking_error_m", "mean"),
    ("tracking_peak_m", "tracking_error_m", "peak"),
    ("tracking_rms_m", "tracking_error_m", "rms"),
    ("yaw_rate_mean_rad_s", "yaw_rate_error_rad_s", "mean"),
    ("yaw_rate_peak_rad_s", "yaw_rate_error_rad_s", "peak"),
    ("sideslip_mean_rad", "sideslip_error_rad", "mean"),
    ("sideslip_peak_rad", "sideslip_error_rad", "peak"),
    ("du_rms_rad", "steering", "du_rms"),
    ("delay_mean_s", "delay_s", "mean"),
    ("delay_max_s", "delay_s", "max"),
    ("effective_delay_mean_s", "effective_delay_s", "mean"),
    ("solver_p50_ms", "solver_ms", "p50"),
    ("solver_p99_ms", "solver_ms", "p99"),
    ("solver_max_ms", "solver_ms", "max"),
    ("solver_failures", "", "solver_failures"),
    ("relaxations", "", "relaxations"),
    ("overwritten_commands", "", "overwritten_commands"),
    ("nonfinite_samples", "", "nonfinite_samples"),
    ("samples", "", "samples"),
)


def key_metrics(metrics: Mapping[str, object]) -> dict[str, float | int | None]:
    """The :data:`KEY_COLUMNS` of one run's metrics."""
    out: dict[str, float | int | None] = {}
    for col, group, stat in KEY_COLUMNS:
        if group:
            out[col] = metric_value(metrics, group, stat)
        else:
            v = metrics.get(stat)
            out[col] = v if isinstance(v, int | float) and not isinstance(v, bool) else None
    return out


def _cell(v: object) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, float):
        return "nan" if not math.isfinite(v) else f"{v:.10g}"
    return str(v)


def write_csv(
    path: Path, rows: Sequence[Mapping[str, object]], label_columns: Sequence[str]
) -> None:
    """One line per run: ``label_columns`` from the row, then the key metrics of its
    ``metrics``."""
    cols = [*label_columns, *(c for c, _, _ in KEY_COLUMNS)]
    with path.open("w", encoding="utf-8", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(cols)
        for row in rows:
            m = row.get("metrics")
            km = key_metrics(m) if isinstance(m, Mapping) else {}
            w.writerow(
                [_cell(row.get(c)) for c in label_columns]
                + [_cell(km[c]) for c, _, _ in KEY_COLUMNS]
            )


def write_json(path: Path, doc: Mapping[str, object]) -> None:
    """Rounded (10 significant digits), key-sorted, compact JSON (a 720-run file is ~2 MB)."""
    text = json.dumps(round_floats(doc), sort_keys=True, separators=(",", ":"), allow_nan=False)
    path.write_text(text + "\n", encoding="utf-8")


def load_results(path: Path) -> dict[str, object]:
    """Read a ``results.json`` back."""
    from hilbench.limits import LOG_MB, read_json_input

    return read_json_input(path, "results.json", LOG_MB)


def format_interval(entry: Mapping[str, object], digits: int = 4) -> str:
    """``1.354 ± 0.052`` (value with the half-width of its interval)."""
    mean, hi = entry.get("mean"), entry.get("hi")
    if not isinstance(mean, int | float) or not math.isfinite(mean):
        return "n/a"
    text = f"{mean:.{digits}g}"
    if isinstance(hi, int | float):
        text += f" ± {hi - mean:.2g}"
    return text


def pct_significance(entry: object) -> int:
    """-1 / +1 when the 95 % interval of a paired % change lies wholly below / above 0, else 0
    (no entry, the baseline itself, or an interval that contains 0: not significant)."""
    if not isinstance(entry, Mapping):
        return 0
    mean, lo, hi = entry.get("mean"), entry.get("lo"), entry.get("hi")
    if not isinstance(mean, int | float) or not isinstance(hi, int | float):
        return 0
    low = lo if isinstance(lo, int | float) else 2 * mean - hi
    if not (math.isfinite(low) and math.isfinite(hi)):
        return 0
    return -1 if hi < 0 else (1 if low > 0 else 0)


def format_pct(entry: object) -> str:
    """``-54.6 ± 5.2 %`` (paired % change ± half-width of its symmetric t-interval), ``-``
    for none (the baseline itself)."""
    if not isinstance(entry, Mapping):
        return "-"
    mean, hi = entry.get("mean"), entry.get("hi")
    if not isinstance(mean, int | float) or not math.isfinite(mean):
        return "n/a"
    if isinstance(hi, int | float):
        return f"{mean:+.1f} ± {hi - mean:.1f} %"
    return f"{mean:+.1f} %"


def markdown_table(
    table: Sequence[Mapping[str, object]],
    *,
    baseline: str,
    metrics: tuple[CompareMetric, ...] = COMPARE_METRICS,
) -> str:
    """The comparison table as Markdown: value ± 95 % half-width, then paired % vs baseline."""
    head = ["distribution", "peak [Ts]", "controller", "seeds"]
    for cm in metrics:
        head += [f"{cm.label} [{cm.unit}]", f"% vs {baseline}"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for row in table:
        cells = [str(row.get("distribution")), f"{row.get('peak_ts')}", str(row.get("controller"))]
        cells.append(str(row.get("seeds")))
        for cm in metrics:
            e = row.get(cm.key)
            if not isinstance(e, Mapping):
                cells += ["", ""]
                continue
            v = e.get("value")
            cells.append(format_interval(v) if isinstance(v, Mapping) else "")
            cells.append(format_pct(e.get("pct")))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
