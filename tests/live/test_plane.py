"""The plane view of the live panel (hilbench/live/plane.py): the road and the driven path as
a Braille raster, one scale in x and y unless the road is flat, bounded whatever is added."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hilbench.live.plane import PlaneMap, PlaneView
from hilbench.track.base import FloatArray
from hilbench.track.curves import Circle
from hilbench.track.path import Path

_BITS = ((0x01, 0x02, 0x04, 0x40), (0x08, 0x10, 0x20, 0x80))


def _dots(view: PlaneView, kind: str | None = None) -> list[tuple[int, int]]:
    """Dot coordinates (column from the left, row from the top) of the cells of ``kind``."""
    out = []
    for r, (row, kinds) in enumerate(zip(view.rows, view.styles, strict=True)):
        for c, (ch, k) in enumerate(zip(row, kinds, strict=True)):
            if (kind is not None and k != kind) or not 0x2800 <= ord(ch) <= 0x28FF:
                continue
            bits = ord(ch) - 0x2800
            out += [
                (2 * c + i, 4 * r + j) for i in range(2) for j in range(4) if bits & _BITS[i][j]
            ]
    return out


class _Line:
    """A straight road of ``length`` m along +x, offset ``wiggle`` m at its middle."""

    continuous_heading = True

    def __init__(self, length: float, wiggle: float = 0.0) -> None:
        self.s0, self.s1, self.length, self.wiggle = 0.0, length, length, wiggle

    def evaluate(self, s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        s = np.asarray(s, dtype=np.float64)
        bump = self.wiggle * np.exp(-(((s - self.length / 2) / (0.05 * self.length)) ** 2))
        zero = np.zeros_like(s)
        return s, bump, zero, zero


def test_a_circle_is_round_at_one_scale() -> None:
    m = PlaneMap(Path(Circle(50.0), name="c", closed=True, laps=2), cols=40, rows=20)
    v = m.view()
    assert m.stretch == 1.0 and "lateral" not in v.note
    assert len(v.rows) == 20 and all(
        len(r) == 40 == len(k) for r, k in zip(v.rows, v.styles, strict=True)
    )
    dots = np.array(_dots(v, "r"), float)
    # one scale: every road dot at the same distance from the centre (within a dot and a half)
    centre = dots.mean(axis=0)
    radius = np.hypot(*(dots - centre).T)
    assert radius.max() - radius.min() < 3.0
    assert 30 < radius.mean() < 40  # the circle fills the 80 x 80 dot box, less its margin
    assert all(k in " r" for k in "".join(v.styles))  # nothing driven yet


def test_driven_samples_and_the_vehicle_marker() -> None:
    path = Path(Circle(50.0), name="c", closed=True)
    m = PlaneMap(path, cols=40, rows=20)
    for a in np.linspace(0.0, math.pi, 200):  # half a lap, 2 m outside the road
        m.add(52.0 * math.sin(a), 50.0 - 52.0 * math.cos(a))
    v = m.view()
    styles = "".join(v.styles)
    assert styles.count("v") == 1 and styles.count("d") > 10
    r, c = next((r, k.index("v")) for r, k in enumerate(v.styles) if "v" in k)
    assert v.rows[r][c] == "\u25cf"
    assert r <= 1 and 18 <= c <= 21  # the last sample: the top of the circle (x 0, y 102 m)
    # the first half lap turns left from heading +x: the right half (x >= 0) only
    assert all("d" not in k[:19] for k in v.styles)
    m.clear()
    assert set("".join(m.view().styles)) <= {" ", "r"}


def test_a_flat_road_is_stretched_and_says_so() -> None:
    m = PlaneMap(Path(_Line(300.0, 3.5), name="l"), cols=60, rows=12)
    v = m.view()
    assert m.stretch > 4 and f"lateral x {m.stretch:.0f}" in v.note
    rows_used = {r for _, r in _dots(v, "r")}
    assert max(rows_used) - min(rows_used) > 30  # the 3.5 m bump fills most of the 48 dots
    straight = PlaneMap(Path(_Line(300.0), name="l"), cols=60, rows=12)
    assert straight.stretch == 100.0  # bounded: a straight road is one centred row
    assert len({r for _, r in _dots(straight.view(), "r")}) == 1


@pytest.mark.parametrize(
    "x, y", [(1e300, 0.0), (-1e300, 1e300), (math.nan, 0.0), (0.0, math.inf), (5e3, -5e3)]
)
def test_samples_off_the_map_set_no_dot_and_keep_the_marker_in_view(x: float, y: float) -> None:
    m = PlaneMap(Path(Circle(50.0), name="c", closed=True), cols=20, rows=10)
    before = m.view()
    m.add(x, y)
    after = m.view()
    assert "d" not in "".join(after.styles)
    if math.isfinite(x) and math.isfinite(y) and abs(x) < 1e9:
        assert "".join(after.styles).count("v") == 1  # clamped to the edge
    else:
        assert after == before


def test_many_samples_cost_no_memory() -> None:
    m = PlaneMap(Path(Circle(50.0), name="c", closed=True), cols=20, rows=10)
    rng = np.random.default_rng(1)
    for x, y in rng.uniform(-60, 160, size=(20_000, 2)):
        m.add(float(x), float(y))
    v = m.view()
    assert len(v.rows) == 10 and all(len(r) == 20 for r in v.rows)


def test_a_box_too_small_is_refused() -> None:
    with pytest.raises(ValueError, match="cols >= 2 and rows >= 1"):
        PlaneMap(Path(Circle(5.0), name="c", closed=True), cols=1, rows=1)
