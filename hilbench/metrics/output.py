"""Stable JSON output of metrics: rounded floats, sorted keys, one trailing newline."""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path

__all__ = ["SIGNIFICANT_DIGITS", "metrics_json", "round_floats", "write_metrics_json"]

SIGNIFICANT_DIGITS = 10
"""Floats are written with this many significant digits (last-bit noise never shows)."""


def round_floats(value: object, digits: int = SIGNIFICANT_DIGITS) -> object:
    """A copy of ``value`` with every float rounded to ``digits`` significant digits.

    Non-finite floats become None (JSON null) and -0.0 becomes 0.0; mappings become dicts,
    tuples lists; everything else is returned as is.
    """
    if isinstance(value, bool):
        return value
    if isinstance(value, float):
        if not math.isfinite(value):
            return None
        rounded = float(f"{value:.{digits}g}")
        return rounded if rounded != 0.0 else 0.0
    if isinstance(value, Mapping):
        return {str(k): round_floats(v, digits) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [round_floats(v, digits) for v in value]
    return value


def metrics_json(result: Mapping[str, object]) -> str:
    """The metrics as JSON text: rounded floats, sorted keys, indent 2, trailing newline."""
    text = json.dumps(round_floats(result), sort_keys=True, indent=2, allow_nan=False)
    return text + "\n"


def write_metrics_json(path: Path, result: Mapping[str, object]) -> None:
    """Write :func:`metrics_json` to ``path`` atomically (temporary file, then rename)."""
    text = metrics_json(result)
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    done = False
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(text)
        os.chmod(tmp, 0o644)  # mkstemp makes it 0600; a metrics file is for everyone to read
        os.replace(tmp, path)
        done = True
    finally:
        if not done:
            Path(tmp).unlink(missing_ok=True)
