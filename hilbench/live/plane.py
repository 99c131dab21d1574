"""The road and the driven path in the plane, for a terminal: a Braille raster.

A terminal cell holds one Braille character, a 2 x 4 grid of dots, and a terminal cell is
about twice as tall as it is wide, so the dots are about square: one scale in x and y draws
the road undistorted.  The road is rasterised once (:class:`PlaneMap` samples it densely
enough that no two samples are a dot apart); each vehicle sample sets one dot of the driven
layer, so memory and the cost of a sample are bounded whatever the run's length.

A road that is long and straight (the paper's lane change: 3.5 m of lateral travel over
300 m) would be one row of dots at one scale: when the lateral extent at one scale fills less
than a quarter of the height, y is stretched to fill it and the map says by how much
(``lateral x N``).  A closed circuit is drawn for one lap; samples outside the map's box
(the vehicle off the road by more than its margin) set no dot, but the vehicle's marker is
clamped to the edge so it stays in view.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hilbench.track.path import Path

__all__ = ["PlaneMap", "PlaneView"]

# Braille dot bits by (column, row) within a cell, rows from the top (Unicode's numbering).
_BITS = ((0x01, 0x02, 0x04, 0x40), (0x08, 0x10, 0x20, 0x80))
_BRAILLE = 0x2800
_MAX_SAMPLES = 200_000
_MARGIN = 0.04  # of the larger extent, around the road
_MAX_STRETCH = 100.0  # a straight road is not stretched without bound


@dataclass(frozen=True, slots=True)
class PlaneView:
    """What to draw: one string of characters per row, a string of the same length per row
    with one style letter per cell (``r`` road, ``d`` driven, ``v`` vehicle, space empty),
    and the scale note."""

    rows: tuple[str, ...]
    styles: tuple[str, ...]
    note: str


class PlaneMap:
    """The road of ``path`` in a ``cols`` x ``rows`` cell box and the driven dots over it."""

    def __init__(self, path: Path, *, cols: int = 60, rows: int = 12) -> None:
        if cols < 2 or rows < 1:
            raise ValueError(f"PlaneMap: expected cols >= 2 and rows >= 1, got {cols} x {rows}")
        self.cols, self.rows = cols, rows
        self.width, self.height = 2 * cols, 4 * rows
        s0 = path.s_start
        s1 = min(path.s_end, s0 + path.length) if path.closed else path.s_end
        coarse = np.linspace(s0, s1, 513)
        cx, cy = np.asarray(path.x(coarse), float), np.asarray(path.y(coarse), float)
        x_lo, x_hi, y_lo, y_hi = float(cx.min()), float(cx.max()), float(cy.min()), float(cy.max())
        span = max(x_hi - x_lo, y_hi - y_lo, 1e-6)
        pad = _MARGIN * span
        w, h = self.width - 1, self.height - 1
        scale = min(w / (x_hi - x_lo + 2 * pad), h / (y_hi - y_lo + 2 * pad))
        self.stretch = 1.0
        if (y_hi - y_lo + 2 * pad) * scale < 0.25 * h:  # a flat road: stretch y to fill
            y_pad = _MARGIN * max(y_hi - y_lo, 1e-6)
            self.stretch = min(_MAX_STRETCH, h / (y_hi - y_lo + 2 * y_pad) / scale)
        self._sx, self._sy = scale, scale * self.stretch
        # centred in both axes
        self._x0 = (x_lo + x_hi) / 2 - w / (2 * self._sx)
        self._y0 = (y_lo + y_hi) / 2 - h / (2 * self._sy)
        self.across_m = (self.width - 1) / self._sx
        """The map's width in metres."""
        dots = max(self.width, self.height)
        n = int(min(_MAX_SAMPLES, max(1024, 4 * dots * (s1 - s0) * max(self._sx, self._sy))))
        s = np.linspace(s0, s1, max(n, 2))
        self._road = bytearray(cols * rows)
        ix, iy = self._dots(np.asarray(path.x(s), float), np.asarray(path.y(s), float))
        inside = ix >= 0
        for flat in np.unique(iy[inside] * self.width + ix[inside]).tolist():
            self._set(self._road, flat % self.width, flat // self.width)
        self._driven = bytearray(cols * rows)
        self._vehicle: tuple[int, int] | None = None

    def _dots(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Dot coordinates (column from the left, row from the bottom), -1 outside."""
        fx = np.rint((x - self._x0) * self._sx)
        fy = np.rint((y - self._y0) * self._sy)
        inside = (fx >= 0) & (fx < self.width) & (fy >= 0) & (fy < self.height)
        return np.where(inside, fx, -1).astype(np.int64), np.where(inside, fy, -1).astype(np.int64)

    def _set(self, layer: bytearray, i: int, j: int) -> None:
        if i < 0 or j < 0:
            return
        top = self.height - 1 - j
        layer[(top // 4) * self.cols + i // 2] |= _BITS[i % 2][top % 4]

    def clear(self) -> None:
        """Forget the driven path (a restarted log)."""
        self._driven = bytearray(self.cols * self.rows)
        self._vehicle = None

    def add(self, x: float, y: float) -> None:
        """One vehicle sample: its dot on the driven layer, the marker moved to it."""
        if not (math.isfinite(x) and math.isfinite(y)):
            return
        fx = (x - self._x0) * self._sx
        fy = (y - self._y0) * self._sy
        if not (abs(fx) < 1e9 and abs(fy) < 1e9):
            return
        i, j = round(fx), round(fy)
        if 0 <= i < self.width and 0 <= j < self.height:
            self._set(self._driven, i, j)
        i = min(max(i, 0), self.width - 1)
        j = min(max(j, 0), self.height - 1)
        self._vehicle = ((self.height - 1 - j) // 4, i // 2)

    def view(self) -> PlaneView:
        """The rows to draw, their styles and the scale note."""
        rows: list[str] = []
        styles: list[str] = []
        road, driven, cols = self._road, self._driven, self.cols
        for r in range(self.rows):
            chars: list[str] = []
            kinds: list[str] = []
            for c in range(cols):
                k = r * cols + c
                bits = road[k] | driven[k]
                if self._vehicle == (r, c):
                    chars.append("\u25cf")
                    kinds.append("v")
                else:
                    chars.append(chr(_BRAILLE + bits) if bits else " ")
                    kinds.append("d" if driven[k] else ("r" if bits else " "))
            rows.append("".join(chars))
            styles.append("".join(kinds))
        note = f"{self.across_m:.0f} m across"
        if self.stretch != 1.0:
            note += f", lateral x {self.stretch:.0f}"
        return PlaneView(tuple(rows), tuple(styles), note)
