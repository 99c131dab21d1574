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

from collections.abc import Sequence

import numpy as np

from hilbench.errors import ConfigError
from hilbench.scenario.waypoints import check_waypoints
from hilbench.track.base import FloatArray, GraphTrack, Section

__all__ = ["WaypointTrack"]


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
