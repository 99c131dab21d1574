"""A reference path from waypoints: a CSV of x, y (optionally speed) smoothed to a C2 spline.

The track interface is a function of the ground-frame x (``y(x)``, heading, curvature), so the
points must advance in x: arc length then grows monotonically, and a repeated point or a step
back (a cusp) is an error.  The path is a natural cubic spline y(x) (scipy): through the
points (``smoothing: null``) or the penalised smoothing spline of ``scipy.interpolate.
make_smoothing_spline`` with ``lam = smoothing``; both are C2 (continuous curvature), with
y'' = 0 at the ends, so the straight extensions before the first and after the last point join
with continuous heading and curvature.  Curvature is y'' / (1 + y'^2)^1.5 (docs/track-and-
delay.md).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from hilbench.errors import ConfigError, ScenarioError
from hilbench.track.base import FloatArray, GraphTrack, Section

__all__ = [
    "MAX_HEADING_DEG",
    "MAX_POINTS",
    "MAX_TURN_DEG",
    "MIN_POINTS",
    "WaypointTrack",
    "check_waypoints",
    "read_waypoints",
]

MIN_POINTS = 4
"""Fewest waypoints (a cubic spline needs four to have a curvature of its own)."""
MAX_POINTS = 2000
"""Most waypoints (the resolved scenario carries them inline, within the YAML node cap)."""
MAX_TURN_DEG = 45.0
"""Largest change of direction between consecutive segments; more is a cusp (or a typo)."""
MAX_HEADING_DEG = 60.0
"""Largest segment heading from +x: the plant and the references advance along x."""

FIELD = "track.waypoints_file"


def check_waypoints(rows: Sequence[Sequence[float]], where: Sequence[str]) -> None:
    """Check the points; ``where[i]`` names point i (``line 7`` or ``track.waypoints[6]``).

    Raises ValueError("<where>: expected ..., got ...") on the first problem.
    """
    if len(rows) < MIN_POINTS:
        raise ValueError(f"expected at least {MIN_POINTS} points, got {len(rows)}")
    if len(rows) > MAX_POINTS:
        raise ValueError(f"expected at most {MAX_POINTS} points, got {len(rows)}")
    width = len(rows[0])
    for i, r in enumerate(rows):
        if len(r) not in (2, 3) or len(r) != width:
            raise ValueError(f"{where[i]}: expected {width} numbers (x, y[, speed]), got {len(r)}")
        if not all(isinstance(v, int | float) and math.isfinite(v) for v in r):
            raise ValueError(f"{where[i]}: expected finite numbers, got {list(r)}")
        if width == 3 and not r[2] > 0:
            raise ValueError(f"{where[i]}: expected a speed > 0 m/s, got {r[2]!r}")
    prev: float | None = None
    for i in range(1, len(rows)):
        dx, dy = rows[i][0] - rows[i - 1][0], rows[i][1] - rows[i - 1][1]
        if dx == 0 and dy == 0:
            raise ValueError(f"{where[i]}: expected a new point, got a duplicate of the last one")
        if dx <= 0:
            raise ValueError(
                f"{where[i]}: expected x increasing (monotonic arc length along x), "
                f"got x {rows[i][0]!r} after {rows[i - 1][0]!r}"
            )
        heading = math.degrees(math.atan2(dy, dx))
        if abs(heading) > MAX_HEADING_DEG:
            raise ValueError(
                f"{where[i]}: expected a segment heading within +-{MAX_HEADING_DEG:g} deg of +x, "
                f"got {heading:.1f} deg"
            )
        if prev is not None:
            turn = abs(heading - prev)
            if turn > MAX_TURN_DEG:
                raise ValueError(
                    f"{where[i - 1]}: expected a turn of at most {MAX_TURN_DEG:g} deg between "
                    f"segments, got {turn:.1f} deg (a cusp)"
                )
        prev = heading


def read_waypoints(path: Path) -> list[list[float]]:
    """The points of a waypoints CSV (``#`` comments, an optional header line), checked.

    Every problem is one ScenarioError naming the file, ``track.waypoints_file``, the line
    and what was expected.
    """
    from hilbench.errors import InputError
    from hilbench.limits import read_text_input

    try:  # a regular file, bounded like every input (a FIFO must not hang the loader)
        text = read_text_input(path, "waypoints CSV")
    except InputError as exc:
        raise ScenarioError(str(path), FIELD, f"expected a readable CSV of x,y: {exc}") from None
    rows: list[list[float]] = []
    lines: list[str] = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        item = line.split("#", 1)[0].strip()
        if not item:
            continue
        parts = [p.strip() for p in item.split(",")]
        vals: list[float] = []
        for p in parts:
            try:
                vals.append(float(p))
            except ValueError:
                vals.append(math.nan)
        if not rows and all(math.isnan(v) for v in vals):
            continue  # a header such as "x,y,speed"
        if len(parts) not in (2, 3):
            raise ScenarioError(
                str(path), FIELD, f"line {lineno}: expected x,y or x,y,speed, got '{item}'"
            )
        rows.append(vals)
        lines.append(f"line {lineno}")
    try:
        check_waypoints(rows, lines)
    except ValueError as exc:
        raise ScenarioError(str(path), FIELD, str(exc)) from None
    return rows


class WaypointTrack(GraphTrack):
    """A C2 path y(x) through (or near) waypoints; straight extensions outside them."""

    def __init__(
        self,
        points: Sequence[Sequence[float]],
        *,
        smoothing: float | None = None,
        name: str = "waypoints",
    ) -> None:
        try:
            check_waypoints(points, [f"track.waypoints[{i}]" for i in range(len(points))])
        except ValueError as exc:
            raise ConfigError(f"track.waypoints: {exc}") from None
        arr = np.asarray(points, dtype=np.float64)
        x, y = arr[:, 0], arr[:, 1]
        # scipy.interpolate on first use: it pulls in scipy.special, which the node
        # processes otherwise never import (their start-up time, docs/bench.md)
        from scipy.interpolate import CubicSpline, make_smoothing_spline

        if smoothing is None:
            self.spline = CubicSpline(x, y, bc_type="natural")
        else:
            self.spline = make_smoothing_spline(x, y, lam=smoothing)
        self.name = name
        self.x_start = float(x[0])
        self.x_end = float(x[-1])
        self.sections: tuple[Section, ...] = (Section("path", self.x_start, self.x_end),)
        self.speed_mps: FloatArray | None = arr[:, 2].copy() if arr.shape[1] == 3 else None
        """The CSV's speed column (m/s), kept for reference; the run drives ``speed_kmh``."""
        self._ends = [
            (float(self.spline(e)), float(self.spline(e, 1))) for e in (self.x_start, self.x_end)
        ]

    def _derivs(self, x: FloatArray | float) -> tuple[FloatArray, FloatArray, FloatArray]:
        xs = np.asarray(x, dtype=np.float64)
        xc = np.clip(xs, self.x_start, self.x_end)
        y = np.asarray(self.spline(xc), dtype=np.float64)
        dy = np.asarray(self.spline(xc, 1), dtype=np.float64)
        ddy = np.asarray(self.spline(xc, 2), dtype=np.float64)
        out = xs != xc
        if np.any(out):  # straight lines beyond the ends, along the end headings
            y = np.where(out, y + dy * (xs - xc), y)
            ddy = np.where(out, 0.0, ddy)
        return y, dy, ddy
