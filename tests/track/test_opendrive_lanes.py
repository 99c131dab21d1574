"""Lane centres read from OpenDRIVE documents: offsets, arc length, direction, consistency."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from hilbench.track.opendrive import read_opendrive_lane
from tests.track.xodr import LANE_W, geometry, lane, road_xml, section, write

MM = 1e-3


def test_lane_offset_on_a_straight(tmp_path: Path) -> None:
    text = road_xml(
        [geometry(0.0, 0.0, 0.0, 0.0, 200.0, "<line/>")],
        lane_offset='<laneOffset s="0" a="0.5" b="0" c="0" d="0"/>',
    )
    c = read_opendrive_lane(write(tmp_path, text))
    assert (c.s0, c.info.lane, c.info.reversed) == (0.0, -1, False)
    assert c.s1 == pytest.approx(200.0, abs=1e-9)
    u = np.linspace(0.0, 200.0, 51)
    x, y, h, k = c.evaluate(u)
    assert np.allclose(x, u, atol=MM) and np.allclose(y, 0.5 - LANE_W / 2, atol=1e-12)
    assert np.all(h == 0.0) and np.all(k == 0.0)


@pytest.mark.parametrize(("k", "lid"), [(0.02, -1), (0.02, -2), (-0.01, -1), (0.015, 1)])
def test_lane_offset_on_an_arc(tmp_path: Path, k: float, lid: int) -> None:
    rad, length = 1.0 / k, 100.0
    right = lane(-2) + lane(-1)
    text = road_xml(
        [geometry(0.0, 0.0, 0.0, 0.0, length, f'<arc curvature="{k!r}"/>')],
        sections=[section(left=lane(1), right=right)],
        lane_offset='<laneOffset s="0" a="0.25" b="0" c="0" d="0"/>',
    )
    c = read_opendrive_lane(write(tmp_path, text), lane=lid)
    t = 0.25 + (LANE_W * (abs(lid) - 0.5)) * (1 if lid > 0 else -1)
    rc = rad - t  # the lane centre's radius about the arc's centre (signed)
    theta = k * length
    assert c.s1 == pytest.approx(abs(rc * theta), abs=1e-8)
    u = np.linspace(c.s0, c.s1, 61)
    x, y, h, kc = c.evaluate(u)
    assert np.allclose(np.hypot(x, y - rad), abs(rc), atol=1e-9)
    drive = -1.0 if lid > 0 else 1.0  # a left lane is driven against s (RHT)
    assert np.allclose(kc, drive / rc, rtol=1e-9)
    ang = u / rc * drive  # heading turned, starting at 0 (or pi at s_end for the left lane)
    if lid > 0:
        assert np.allclose(h, theta + np.pi - u / rc, atol=1e-9)
    else:
        assert np.allclose(h, ang, atol=1e-9)


def _fd_check(c: object, n: int = 4001) -> None:
    from hilbench.track.opendrive import LaneCentreLine

    assert isinstance(c, LaneCentreLine)
    u = np.linspace(c.s0, c.s1, n)
    x, y, h, k = c.evaluate(u)
    du = u[1] - u[0]
    # the curvature may jump at a break (element, section, record start): not there
    brk = c.lane_s(np.array(sorted({b for b in c.plan.breaks() + c.offset.breaks()})))
    near = np.min(np.abs(u[:, None] - brk[None, :]), axis=1) < 3 * du
    # central differences of x(u), y(u): unit speed, heading, curvature
    dx, dy = np.gradient(x, du), np.gradient(y, du)
    ddx, ddy = np.gradient(dx, du), np.gradient(dy, du)
    inner = ~near
    inner[:2] = inner[-2:] = False
    assert np.allclose(np.hypot(dx, dy)[inner], 1.0, atol=1e-5)
    fd_h = np.arctan2(dy, dx)
    assert np.allclose(np.angle(np.exp(1j * (fd_h - h)))[inner], 0.0, atol=1e-5)
    fd_k = dx * ddy - dy * ddx
    assert np.allclose(fd_k[inner], k[inner], atol=2e-4)
    assert np.allclose(np.gradient(np.unwrap(h), du)[inner], k[inner], atol=2e-4)


def test_heading_and_curvature_match_finite_differences(tmp_path: Path) -> None:
    """Line, spiral, arc, spiral, paramPoly3, with a cubic width and laneOffset."""
    g = [
        geometry(0.0, 0.0, 0.0, 0.0, 30.0, "<line/>"),
        geometry(30.0, 30.0, 0.0, 0.0, 40.0, '<spiral curvStart="0" curvEnd="0.02"/>'),
    ]
    text = road_xml(g)  # first pass to find the spiral's end, then the rest from it
    c = read_opendrive_lane(write(tmp_path, text), s_end=70.0)
    end = c.plan(np.array([70.0]))
    x2, y2, h2 = float(end.x[0]), float(end.y[0]), float(end.h[0])
    g.append(geometry(70.0, x2, y2, h2, 50.0, '<arc curvature="0.02"/>'))
    end = c.plan.elements[1].at(np.array([40.0]))  # unchanged, used to check the chain
    assert float(end.h[0]) == pytest.approx(h2)
    width = '<width sOffset="0" a="3.0" b="0.01" c="1e-4" d="-1e-6"/>'
    text = road_xml(
        g,
        sections=[section(right=lane(-1, width=width))],
        lane_offset='<laneOffset s="10" a="0" b="0.02" c="-2e-4" d="0"/>',
    )
    _fd_check(read_opendrive_lane(write(tmp_path, text)))


def test_lane_sections_and_width_records(tmp_path: Path) -> None:
    w2 = (
        '<width sOffset="0" a="3.5" b="0" c="0" d="0"/>'
        '<width sOffset="20" a="3.5" b="0" c="0.001" d="-1e-5"/>'
    )
    text = road_xml(
        [geometry(0.0, 0.0, 0.0, 0.0, 150.0, '<arc curvature="0.004"/>')],
        sections=[section(0.0), section(60.0, right=lane(-1, width=w2))],
    )
    c = read_opendrive_lane(write(tmp_path, text))
    _fd_check(c)
    # at reference s 130 (second section, second record at 80): 3.5 + 0.001*50^2 - 1e-5*50^3
    s = np.array([130.0])
    w = 3.5 + 0.001 * 2500 - 1e-5 * 125000
    assert float(c.offset(s)[0][0]) == pytest.approx(-w / 2)
    u = c.lane_s(s)
    assert float(c.reference_s(u)[0]) == pytest.approx(130.0, abs=1e-9)


def test_default_lane_skips_non_driving_lanes_and_s_range(tmp_path: Path) -> None:
    right = lane(-1, kind="shoulder") + lane(-2) + lane(-3)
    text = road_xml(
        [geometry(0.0, 0.0, 0.0, 0.0, 100.0, "<line/>")], sections=[section(right=right)]
    )
    c = read_opendrive_lane(write(tmp_path, text), s_start=20.0, s_end=70.0)
    assert (c.info.lane, c.info.lane_type) == (-2, "driving")
    assert c.s1 == pytest.approx(50.0)
    x, y, _, _ = c.evaluate(np.array([0.0, 50.0]))
    assert np.allclose(x, [20.0, 70.0]) and np.allclose(y, -1.5 * LANE_W)


def test_full_circle_and_its_arc_length(tmp_path: Path) -> None:
    rad = 40.0
    text = road_xml(
        [geometry(0.0, 0.0, 0.0, 0.0, 2 * math.pi * rad, f'<arc curvature="{1 / rad!r}"/>')]
    )
    c = read_opendrive_lane(write(tmp_path, text))
    assert c.s1 == pytest.approx(2 * math.pi * (rad + LANE_W / 2), abs=1e-8)
    x, y, h, _ = c.evaluate(np.array([c.s0, c.s1]))
    assert np.allclose(x, 0.0, atol=1e-9) and np.allclose(y, -LANE_W / 2, atol=1e-9)
    assert h[1] - h[0] == pytest.approx(2 * math.pi)


def test_heading_continuous_across_a_wrapped_hdg(tmp_path: Path) -> None:
    """A file that writes the second element's hdg as -pi/2 + 2 pi: same direction."""
    rad = 20.0
    q = math.pi * rad / 2
    g = [
        geometry(0.0, 0.0, 0.0, -math.pi / 2, q, f'<arc curvature="{1 / rad!r}"/>'),
        geometry(q, rad, -rad, 0.0 + 2 * math.pi, 30.0, "<line/>"),
    ]
    c = read_opendrive_lane(write(tmp_path, road_xml(g)))
    _, _, h, _ = c.evaluate(np.linspace(c.s0, c.s1, 200))
    assert np.all(np.abs(np.diff(h)) < 0.05)
    assert h[-1] == pytest.approx(0.0)


def test_lane_renumbered_by_its_successor_link(tmp_path: Path) -> None:
    """A right turn lane opens beside the reference line at s 50 (width 0 -> 3.5 m over 30 m,
    smoothstep): the through lane, -1 before, is -2 after (lane link), and moves out by 3.5 m
    without a jump."""
    w = LANE_W
    link = '<lane id="-1" type="driving" level="false"><link><successor id="-2"/></link>'
    sec1 = section(0.0, right=link + f'<width sOffset="0" a="{w}" b="0" c="0" d="0"/></lane>')
    c3, d3 = 3 * w / 30**2, -2 * w / 30**3
    taper = (
        f'<width sOffset="0" a="0" b="0" c="{c3!r}" d="{d3!r}"/>'
        f'<width sOffset="30" a="{w}" b="0" c="0" d="0"/>'
    )
    sec2 = section(50.0, right=lane(-1, width=taper) + lane(-2))
    text = road_xml([geometry(0.0, 0.0, 0.0, 0.0, 150.0, "<line/>")], sections=[sec1, sec2])
    c = read_opendrive_lane(write(tmp_path, text))
    assert c.offset.lane_ids == [-1, -2]
    _x, y, _, _ = c.evaluate(c.lane_s(np.array([10.0, 50.0, 65.0, 120.0])))
    assert np.allclose(y, [-w / 2, -w / 2, -w / 2 - w / 2, -w / 2 - w], atol=1e-9)
    _fd_check(c)
    # without the link the lane keeps its id: the new lane -1 has no width at s 50
    plain = text.replace('<link><successor id="-2"/></link>', "")
    from hilbench.errors import RoadError

    with pytest.raises(RoadError, match="ends at s 50"):
        read_opendrive_lane(write(tmp_path, plain))


@pytest.mark.parametrize("lid", [-2, -1, 1])
def test_cubic_offset_and_widths_on_a_straight_are_their_closed_form(
    tmp_path: Path, lid: int
) -> None:
    # on a reference line along +x, the centre of lane -2 is y = o(x) - w1(x) - w2(x) / 2
    # (o the laneOffset, w the lane widths, each a cubic of s = x): every point the path
    # gives lies on that curve, and the path's own length is the curve's arc length
    o = (0.3, 0.004, -2e-5, 4e-8)
    w1 = (3.5, -0.002, 1e-5, -1e-8)
    w2 = (3.0, 0.003, -1.5e-5, 2e-8)
    w3 = (3.2, 0.001, 0.0, 0.0)

    def rec(tag: str, c: tuple[float, ...]) -> str:
        return f'<{tag} s="0" a="{c[0]!r}" b="{c[1]!r}" c="{c[2]!r}" d="{c[3]!r}"/>'

    def width(c: tuple[float, ...]) -> str:
        return rec("width", c).replace('s="0"', 'sOffset="0"')

    length = 200.0
    text = road_xml(
        [geometry(0.0, 0.0, 0.0, 0.0, length, "<line/>")],
        sections=[
            section(left=lane(1, width(w3)), right=lane(-2, width(w2)) + lane(-1, width(w1)))
        ],
        lane_offset=rec("laneOffset", o),
    )
    c = read_opendrive_lane(write(tmp_path, text), lane=lid)

    def cubic(cf: tuple[float, ...], s: Any) -> Any:
        return cf[0] + cf[1] * s + cf[2] * s**2 + cf[3] * s**3

    def centre(x: Any) -> Any:
        if lid == -1:
            return cubic(o, x) - cubic(w1, x) / 2
        if lid == -2:
            return cubic(o, x) - cubic(w1, x) - cubic(w2, x) / 2
        return cubic(o, x) + cubic(w3, x) / 2

    u = np.linspace(c.s0, c.s1, 2001)
    x, y, _, _ = c.evaluate(u)
    if lid > 0:  # a left lane is driven against s: from x = length back to 0
        assert x[0] == pytest.approx(length, abs=MM) and x[-1] == pytest.approx(0.0, abs=MM)
    else:
        assert x[0] == pytest.approx(0.0, abs=MM) and x[-1] == pytest.approx(length, abs=MM)
    assert np.max(np.abs(y - centre(x))) < MM
    # the arc length of the closed form y(x), by dense quadrature
    xs = np.linspace(0.0, length, 200_001)
    dy = np.gradient(centre(xs), xs)
    arc = float(np.trapezoid(np.hypot(1.0, dy), xs))
    assert c.s1 - c.s0 == pytest.approx(arc, abs=MM)
