"""Curves in arc length: the y(x) tracks' adapter, a circle, and splines through points.

* :class:`GraphCurve` turns a y(x) :class:`~hilbench.track.base.Track` (ISO 3888, tanh, the
  gate-constrained fit) into a curve in s.  Its closed forms stay the geometry: at x(s) the
  point is (x, y(x)), the heading and curvature the track's own.  Only the parameter is
  numerical: s(x) = integral sqrt(1 + y'^2) dx with y' = tan(heading) on a 0.05 m grid of x
  (Gauss-Legendre, :mod:`hilbench.track.reparam`), x(s) its quintic Hermite inverse.
* :class:`Circle`: x = R sin(s/R), y = R (1 - cos(s/R)) from the origin heading +x, turning
  left; closed, exact.
* :class:`PointSpline`: a C2 cubic spline through (or near) points in any direction, the
  chord length as its parameter, re-parametrised by arc length the same way.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from hilbench.errors import ConfigError
from hilbench.track.base import FloatArray, Track
from hilbench.track.path import Path, PathSection
from hilbench.track.reparam import ArcTable

__all__ = ["GRAPH_GRID_M", "Circle", "GraphCurve", "PointSpline", "as_path", "graph_path"]

GRAPH_GRID_M = 0.05
"""Grid step in x of a y(x) track's arc-length table, m."""
SPLINE_GRID_M = 0.05
"""Largest grid step in chord length of a spline's arc-length table, m (paths up to
``SPLINE_GRID_M * SPLINE_GRID_MAX`` = 52 km long)."""
SPLINE_GRID_MAX = 1 << 20
"""Most intervals of a spline's arc-length table: a longer path gets a coarser grid (its
chord length / this), so memory stays bounded (~130 MiB of table, ~400 MiB at the peak of the
build) however long a path a user gives."""


class GraphCurve:
    """A y(x) track on [x_start, x_end] as a curve in arc length (module docstring)."""

    continuous_heading = True  # atan(y'), within (-pi/2, pi/2)

    def __init__(self, track: Track) -> None:
        self.track = track
        x0, x1 = float(track.x_start), float(track.x_end)
        n = max(2, math.ceil((x1 - x0) / GRAPH_GRID_M)) + 1
        grid = np.linspace(x0, x1, n)
        self._ref = getattr(track, "reference", None)

        def speed(x: FloatArray) -> tuple[FloatArray, FloatArray]:
            th = np.asarray(track.heading(x), dtype=np.float64)
            k = np.asarray(track.curvature(x), dtype=np.float64)
            c = np.cos(th)
            # |r'| = sqrt(1 + y'^2) = 1 / cos(theta); d|r'|/dx = y' y'' / |r'| = kappa tan / cos^2
            return 1.0 / c, k * np.tan(th) / (c * c)

        self.table = ArcTable(grid, speed)
        self.s0 = 0.0
        self.s1 = self.table.length

    def x_of_s(self, s: FloatArray) -> FloatArray:
        return self.table.t_of_s(s)

    def s_of_x(self, x: float) -> float:
        """Arc length at ``x`` (m from x_start; beyond the ends: along the straight lines)."""
        tab = self.table
        if x <= tab.t[0]:
            return float(x - tab.t[0])
        if x >= tab.t[-1]:
            return float(tab.length + (x - tab.t[-1]))
        i = int(np.searchsorted(tab.t, x, side="right") - 1)
        lo, hi = float(tab.s[i]), float(tab.s[i + 1])
        s = lo + (hi - lo) * (x - tab.t[i]) / (tab.t[i + 1] - tab.t[i])
        for _ in range(4):  # Newton on x(s) = x
            xs = float(self.x_of_s(np.array([s]))[0])
            s -= (xs - x) / math.cos(float(self.track.heading(xs)))
        return float(s)

    def evaluate(self, s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        x = self.x_of_s(s)
        if self._ref is not None:
            y, th, k = self._ref(x)
        else:
            tr = self.track
            y, th, k = tr.y(x), tr.heading(x), tr.curvature(x)
        return x, np.asarray(y, np.float64), np.asarray(th, np.float64), np.asarray(k, np.float64)


def graph_path(track: Track) -> Path:
    """The :class:`~hilbench.track.path.Path` of a y(x) track: the run from x_start to x_end,
    its x-sections mapped to arc length (a section [x0, x1) becomes [s(x0), s(x1)))."""
    curve = GraphCurve(track)
    sections = tuple(
        PathSection(sec.name, curve.s_of_x(sec.x0), curve.s_of_x(sec.x1)) for sec in track.sections
    )
    return Path(curve, name=track.name, sections=sections, graph=track)


def as_path(track: Path | Track) -> Path:
    """``track`` itself if it is a :class:`Path`, else the path of the y(x) track."""
    return track if isinstance(track, Path) else graph_path(track)


class Circle:
    """A circle of radius ``radius`` m from the origin heading +x, turning left (exact)."""

    continuous_heading = True  # s / R

    def __init__(self, radius: float) -> None:
        if not (math.isfinite(radius) and radius > 0):
            raise ConfigError(f"track.radius_m: expected a radius > 0 m, got {radius}")
        self.radius = float(radius)
        self.s0 = 0.0
        self.s1 = 2.0 * math.pi * self.radius

    def evaluate(self, s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        r = self.radius
        a = np.asarray(s, dtype=np.float64) / r
        return r * np.sin(a), r * (1.0 - np.cos(a)), a, np.full_like(a, 1.0 / r)


class PointSpline:
    """A C2 cubic spline through points in any direction (module docstring).

    Parameter u = cumulative chord length.  Open: natural end conditions (no curvature at the
    ends), or, with ``smoothing``, scipy's penalised ``make_smoothing_spline`` of x(u) and
    y(u) with ``lam = smoothing``.  ``closed``: a periodic spline through the points and back
    to the first (C2 all round; no smoothing).  The arc-length table uses a grid of at most
    0.05 m in u with the spline's knots among its nodes.
    """

    def __init__(
        self, points: FloatArray, *, smoothing: float | None = None, closed: bool = False
    ) -> None:
        from scipy.interpolate import CubicSpline, make_smoothing_spline

        pts = np.asarray(points, dtype=np.float64)[:, :2]
        if closed:
            if smoothing is not None:
                raise ConfigError("track.smoothing: expected null for a closed path (periodic)")
            if not np.array_equal(pts[0], pts[-1]):
                pts = np.vstack([pts, pts[:1]])
        chord = np.hypot(*np.diff(pts, axis=0).T)
        if np.any(chord <= 0):
            raise ConfigError("track.waypoints: expected distinct consecutive points")
        u = np.concatenate(([0.0], np.cumsum(chord)))
        self._sx: Any
        self._sy: Any
        if closed:
            self._sx = CubicSpline(u, pts[:, 0], bc_type="periodic")
            self._sy = CubicSpline(u, pts[:, 1], bc_type="periodic")
        elif smoothing is None:
            self._sx = CubicSpline(u, pts[:, 0], bc_type="natural")
            self._sy = CubicSpline(u, pts[:, 1], bc_type="natural")
        else:
            self._sx = make_smoothing_spline(u, pts[:, 0], lam=smoothing)
            self._sy = make_smoothing_spline(u, pts[:, 1], lam=smoothing)
        step = max(SPLINE_GRID_M, float(u[-1]) / SPLINE_GRID_MAX)
        sub = np.maximum(1, np.ceil(chord / step)).astype(int)
        grid = np.concatenate(
            [np.linspace(u[i], u[i + 1], sub[i] + 1)[:-1] for i in range(chord.size)] + [u[-1:]]
        )

        def speed(q: FloatArray) -> tuple[FloatArray, FloatArray]:
            dx, dy, ddx, ddy = self._sx(q, 1), self._sy(q, 1), self._sx(q, 2), self._sy(q, 2)
            sp = np.hypot(dx, dy)
            return sp, (dx * ddx + dy * ddy) / sp

        self.table = ArcTable(grid, speed)
        self.s0 = 0.0
        self.s1 = self.table.length

    def evaluate(self, s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        u = self.table.t_of_s(s)
        sx, sy = self._sx, self._sy
        dx, dy, ddx, ddy = sx(u, 1), sy(u, 1), sx(u, 2), sy(u, 2)
        sp = np.hypot(dx, dy)
        k = (dx * ddy - dy * ddx) / sp**3
        return (
            np.asarray(sx(u), np.float64),
            np.asarray(sy(u), np.float64),
            np.arctan2(dy, dx),
            np.asarray(k, np.float64),
        )
