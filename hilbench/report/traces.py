"""Read a run's ``trace.csv`` (columns: :data:`hilbench.core.trace.TRACE_COLUMNS`) into arrays.

Units as written by the simulator: time s, positions m, angles rad, yaw rate rad/s; empty
cells (e.g. ``applied_value`` before the first latch) become NaN.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np
import numpy.typing as npt

from hilbench.errors import ConfigError

__all__ = ["Trace", "load_trace", "sideslip"]

FloatArray = npt.NDArray[np.float64]
Trace = dict[str, FloatArray]


def _num(text: str) -> float:
    if text == "":
        return math.nan
    return float(text)


def load_trace(path: Path) -> Trace:
    """Every column of ``trace.csv`` as a float array (NaN for empty cells)."""
    from hilbench.limits import LOG_MB, open_input

    fh = io.TextIOWrapper(open_input(path, "trace.csv", LOG_MB), encoding="utf-8", newline="")
    with fh:
        reader = csv.reader(fh)
        try:
            header = next(reader, None)
            if not header:
                raise ConfigError(f"{path}: empty trace")
            cols: list[list[float]] = [[] for _ in header]
            for row in reader:
                if len(row) != len(header):
                    raise ConfigError(
                        f"{path}: line {reader.line_num}: expected {len(header)} cells, "
                        f"got {len(row)} (a truncated or edited trace)"
                    )
                for i, cell in enumerate(row):
                    cols[i].append(_num(cell))
        except (ValueError, UnicodeDecodeError, csv.Error) as exc:
            raise ConfigError(
                f"{path}: line {reader.line_num}: expected numbers, got {exc}"
            ) from None
    try:
        return {
            name: np.asarray(vals, dtype=np.float64)
            for name, vals in zip(header, cols, strict=True)
        }
    except ValueError as exc:  # pragma: no cover - a hand-edited file
        raise ConfigError(f"{path}: malformed trace: {exc}") from None


def sideslip(tr: Trace) -> FloatArray:
    """Vehicle sideslip beta = atan2(vy, max(vx, 0.1)) in rad (as ``VehicleState.beta``)."""
    return np.arctan2(tr["vy"], np.maximum(tr["vx"], 0.1))
