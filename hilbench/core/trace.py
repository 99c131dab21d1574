"""The decoded signal trace: one CSV row per controller period, streamed to disk."""

from __future__ import annotations

import math
from pathlib import Path
from types import TracebackType
from typing import IO

__all__ = ["TRACE_COLUMNS", "TraceWriter", "format_value"]

#: Column order of trace.csv (units in docs/metrics.md).
TRACE_COLUMNS: tuple[str, ...] = (
    "k",
    "t",
    "x",
    "y",
    "psi",
    "vx",
    "vy",
    "r",
    "delta",
    "delta_rate",
    "ay",
    "alpha_f",
    "alpha_r",
    "y_ref",
    "e_y",
    "s",
    "x_ref",
    "cmd",
    "cmd_seq",
    "drawn_delay",
    "applied_seq",
    "applied_value",
    "applied_sent",
    "applied_arrived",
    "overwritten",
    "np",
    "nc",
    "delay_bound",
    "tau_est",
    "failed",
)


def format_value(v: float | int | bool | None) -> str:
    """Stable text for a value: integers as is, floats with 10 significant digits."""
    if v is None:
        return ""
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, int):
        return str(v)
    if not math.isfinite(v):
        return "nan"
    text = f"{v:.10g}"
    return "0" if text == "-0" else text


class TraceWriter:
    """Writes ``trace.csv`` row by row (memory stays flat for any run length)."""

    def __init__(self, path: Path | None) -> None:
        self._fh: IO[str] | None = None
        if path is not None:
            self._fh = path.open("w", encoding="utf-8", newline="\n")
            self._fh.write(",".join(TRACE_COLUMNS) + "\n")

    @property
    def enabled(self) -> bool:
        """True while the file is open (a writer without a path writes nothing)."""
        return self._fh is not None

    def row(self, values: dict[str, float | int | bool | None]) -> None:
        if self._fh is not None:
            self._fh.write(",".join(format_value(values.get(c)) for c in TRACE_COLUMNS) + "\n")

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def __enter__(self) -> TraceWriter:
        return self

    def __exit__(
        self, et: type[BaseException] | None, ev: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()
