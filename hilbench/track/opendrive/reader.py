"""Read one lane of one road of an OpenDRIVE (.xodr) file into a :class:`LaneCentreLine`.

Only what the lane centre needs is read: the road's planView (line, arc, spiral, poly3,
paramPoly3), its laneOffset records and its lane sections' lane ids, types and width
records.  Every number is checked finite; every problem is one RoadError line naming the file,
the element (an XPath-like ``road[@id='1']/planView/geometry[2]@length``) and what was
expected.  Choices (tolerances, lane selection, direction): docs/roads.md.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path
from xml.etree import ElementTree

import numpy as np

from hilbench.track.opendrive.centre import LaneCentreLine, LaneInfo, centre_at
from hilbench.track.opendrive.geometry import Arc, Cubic, Element, Line, Spiral
from hilbench.track.opendrive.lanes import DRIVABLE, Lane, LaneOffsetFn, LaneSection
from hilbench.track.opendrive.piecewise import CubicRecords, PlanView
from hilbench.track.xmlsafe import XmlFile, read_xml

__all__ = ["GAP_M", "lane_of_road", "open_opendrive", "read_opendrive_lane"]

#: Largest gap (m) accepted between consecutive planView elements, and between the lane
#: centre's two sides of a section, record or element boundary: more is a broken road.
GAP_M = 0.01
#: A lane narrower than this (m) inside the chosen range has ended there.
MIN_WIDTH_M = 0.01
_S_TOL = 1e-6
MAX_ROAD_M = 1.0e6
"""Longest plan view read, m (1000 km): the checks and the arc-length table sample a road
every metre or finer, so a longer one (a 1e9 m line in a 300-byte file) would need tens of
GiB; no drive of the bench comes near it."""


def read_opendrive_lane(
    path: Path,
    *,
    road: str | None = None,
    lane: int | None = None,
    s_start: float | None = None,
    s_end: float | None = None,
    label: str | None = None,
) -> LaneCentreLine:
    """The centre line of ``lane`` of ``road`` (ids; defaults: the first road, the first
    drivable lane right of the reference line) from reference s ``s_start`` to ``s_end``
    (defaults: the whole road).  ``label`` names the file in messages (default: ``path``)."""
    return lane_of_road(open_opendrive(path, label), road, lane, s_start, s_end)


def open_opendrive(path: Path, label: str | None = None) -> XmlFile:
    """The parsed OpenDRIVE file (root element checked)."""
    doc = XmlFile(Path(label) if label else path, read_xml(path, "OpenDRIVE road file"))
    if doc.root.tag != "OpenDRIVE":
        doc.fail(doc.root.tag, "expected the root element OpenDRIVE")
    return doc


def lane_of_road(
    doc: XmlFile,
    road: str | None,
    lane: int | None,
    s_start: float | None = None,
    s_end: float | None = None,
) -> LaneCentreLine:
    """:func:`read_opendrive_lane` on a parsed file."""
    el, where, road_id = _pick_road(doc, road)
    plan = PlanView(_plan_view(doc, el, where))
    lo = 0.0 if s_start is None else float(s_start)
    hi = plan.s_end if s_end is None else float(s_end)
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo < 0.0 or hi > plan.s_end + _S_TOL:
        doc.fail(
            where,
            f"expected 0 <= s_start < s_end <= {plan.s_end:.6g} (the road's "
            f"length), got s_start {lo:.6g}, s_end {hi:.6g}",
        )
    hi = min(hi, plan.s_end)
    if hi - lo <= 0.0:
        doc.fail(where, f"expected s_start < s_end, got s_start {lo:.6g}, s_end {hi:.6g}")
    lane_offset = _lane_offsets(doc, el, where)
    sections = _sections(doc, el, where, plan.s_end)
    chosen = [sec for sec in sections if sec.s < hi - _S_TOL and sec.s_end > lo + _S_TOL]
    lane_id, lane_type = _pick_lane(doc, where, chosen, lane)
    lane_ids = _lane_through(doc, where, chosen, lane_id)
    _check_lane(doc, where, chosen, lane_ids, lo, hi)
    offset = LaneOffsetFn(lane_ids, chosen, lane_offset)
    breaks = plan.breaks() + offset.breaks()
    _check_centre(doc, where, plan, offset, lane_id, lo, hi, breaks)
    rule = el.get("rule", "RHT")
    info = LaneInfo(
        file=str(doc.path),
        road=road_id,
        lane=lane_id,
        lane_type=lane_type,
        s_start=lo,
        s_end=hi,
        reversed=(lane_id > 0) == (rule != "LHT"),
    )
    return LaneCentreLine(plan, offset, info, breaks)


def _pick_road(doc: XmlFile, road: str | None) -> tuple[ElementTree.Element, str, str]:
    roads = doc.root.findall("road")
    if not roads:
        doc.fail("OpenDRIVE", "expected at least one road element, got none")
    if road is None:
        el = roads[0]
    else:
        found = [r for r in roads if r.get("id") == str(road)]
        if not found:
            ids = ", ".join(repr(r.get("id")) for r in roads[:10])
            more = f" and {len(roads) - 10} more" if len(roads) > 10 else ""
            doc.fail(f"road[@id='{road}']", f"expected one of the road ids {ids}{more}")
        el = found[0]
    rid = el.get("id", "")
    return el, f"road[@id='{rid}']", rid


def _plan_view(doc: XmlFile, road: ElementTree.Element, where: str) -> list[Element]:
    pv = road.find("planView")
    if pv is None:
        doc.fail(f"{where}/planView", "expected a planView, got none")
    elements: list[Element] = []
    for i, g in enumerate(pv.findall("geometry"), start=1):
        gw = f"{where}/planView/geometry[{i}]"
        s = doc.number(g, gw, "s", nonneg=True)
        x, y, hdg = (doc.number(g, gw, n) for n in ("x", "y", "hdg"))
        length = doc.number(g, gw, "length")
        if length <= 0.0:
            doc.fail(f"{gw}@length", f"expected a length > 0 (m), got {length!r}")
        if s + length > MAX_ROAD_M:
            doc.fail(
                f"{gw}@length",
                f"expected a road of at most {MAX_ROAD_M / 1e3:g} km (s + length), "
                f"got s {s:.9g} + length {length:.9g} m",
            )
        kids = list(g)
        if len(kids) != 1:
            doc.fail(
                gw,
                f"expected one of line, arc, spiral, poly3, paramPoly3, got "
                f"{len(kids)} child elements",
            )
        if elements:
            prev = elements[-1]
            end = prev.at(np.array([prev.length]))
            if abs(s - (prev.s + prev.length)) > max(_S_TOL, 1e-9 * s):
                doc.fail(
                    f"{gw}@s",
                    f"expected {prev.s + prev.length:.9g} (the previous "
                    f"geometry's s + length), got {s:.9g}",
                )
            gap = math.hypot(float(end.x[0]) - x, float(end.y[0]) - y)
            if gap > GAP_M:
                doc.fail(
                    gw,
                    f"expected to start where geometry[{i - 1}] ends (gap at most "
                    f"{GAP_M} m), got a gap of {gap:.4g} m",
                )
            # heading continuous in s: the same direction, the nearest multiple of 2 pi
            turn = float(end.h[0])
            hdg = turn + (hdg - turn + math.pi) % (2.0 * math.pi) - math.pi
        elif s != 0.0:
            doc.fail(f"{gw}@s", f"expected the first geometry at s 0, got {s!r}")
        elements.append(_element(doc, kids[0], f"{gw}/{kids[0].tag}", s, x, y, hdg, length))
    if not elements:
        doc.fail(f"{where}/planView", "expected at least one geometry, got none")
    return elements


def _element(
    doc: XmlFile,
    k: ElementTree.Element,
    kw: str,
    s: float,
    x: float,
    y: float,
    hdg: float,
    length: float,
) -> Element:
    if k.tag == "line":
        return Line(s, x, y, hdg, length)
    if k.tag == "arc":
        return Arc(s, x, y, hdg, length, doc.number(k, kw, "curvature"))
    if k.tag == "spiral":
        k0, k1 = doc.number(k, kw, "curvStart"), doc.number(k, kw, "curvEnd")
        return Spiral(s, x, y, hdg, length, k0, k1)
    if k.tag == "poly3":
        v = tuple(doc.number(k, kw, n) for n in "abcd")
        probe = Cubic(s, x, y, hdg, length, v=v, p_end=length)  # type: ignore[arg-type]
        u_end = float(probe.table.param_at(np.array([length]))[0])
        return Cubic(s, x, y, hdg, length, v=v, p_end=u_end)  # type: ignore[arg-type]
    if k.tag == "paramPoly3":
        u = tuple(doc.number(k, kw, f"{n}U") for n in "abcd")
        v = tuple(doc.number(k, kw, f"{n}V") for n in "abcd")
        rng = k.get("pRange", "normalized")
        if rng not in ("normalized", "arcLength"):
            doc.fail(f"{kw}@pRange", f"expected normalized or arcLength, got {rng[:40]!r}")
        p_end = length if rng == "arcLength" else 1.0
        try:
            return Cubic(s, x, y, hdg, length, u=u, v=v, p_end=p_end)  # type: ignore[arg-type]
        except ValueError:
            doc.fail(kw, "expected a curve whose tangent never vanishes (a cusp or a point)")
    doc.fail(kw, "expected one of line, arc, spiral, poly3, paramPoly3")


def _cubic(doc: XmlFile, el: ElementTree.Element, where: str) -> tuple[float, float, float, float]:
    a, b, c, d = (doc.number(el, where, n) for n in "abcd")
    return a, b, c, d


def _lane_offsets(doc: XmlFile, road: ElementTree.Element, where: str) -> CubicRecords:
    lanes = road.find("lanes")
    recs = [] if lanes is None else lanes.findall("laneOffset")
    starts, coeffs = [], []
    for i, r in enumerate(recs, start=1):
        rw = f"{where}/lanes/laneOffset[{i}]"
        starts.append(doc.number(r, rw, "s", nonneg=True))
        coeffs.append(_cubic(doc, r, rw))
    order = np.argsort(starts, kind="stable")
    return CubicRecords([starts[i] for i in order], [coeffs[i] for i in order], zero_before=True)


def _sections(
    doc: XmlFile, road: ElementTree.Element, where: str, road_end: float
) -> list[LaneSection]:
    lanes = road.find("lanes")
    els = [] if lanes is None else lanes.findall("laneSection")
    if not els:
        doc.fail(f"{where}/lanes", "expected at least one laneSection, got none")
    starts = [
        doc.number(e, f"{where}/lanes/laneSection[{i}]", "s", nonneg=True)
        for i, e in enumerate(els, start=1)
    ]
    if any(b < a for a, b in itertools.pairwise(starts)):
        doc.fail(f"{where}/lanes", "expected laneSection elements in increasing s")
    out = []
    for i, (e, s) in enumerate(zip(els, starts, strict=True), start=1):
        sw = f"{where}/lanes/laneSection[{i}]"
        s_end = starts[i] if i < len(starts) else road_end
        found: dict[int, Lane] = {}
        for side in ("left", "right"):
            grp = e.find(side)
            for ln in [] if grp is None else grp.findall("lane"):
                lid = doc.integer(ln, f"{sw}/{side}/lane", "id")
                lw = f"{sw}/{side}/lane[@id='{lid}']"
                w_starts, w_coeffs = [], []
                for j, w in enumerate(ln.findall("width"), start=1):
                    ww = f"{lw}/width[{j}]"
                    w_starts.append(s + doc.number(w, ww, "sOffset", nonneg=True))
                    w_coeffs.append(_cubic(doc, w, ww))
                links = [
                    _link_id(doc, ln.find(f"link/{k}"), f"{lw}/link/{k}")
                    for k in ("predecessor", "successor")
                ]
                found[lid] = Lane(
                    lid, ln.get("type", "none"), CubicRecords(w_starts, w_coeffs), *links
                )
        out.append(LaneSection(i, s, s_end, found))
    return out


def _link_id(doc: XmlFile, el: ElementTree.Element | None, where: str) -> int | None:
    return None if el is None else doc.integer(el, where, "id")


def _pick_lane(
    doc: XmlFile, where: str, chosen: list[LaneSection], lane: int | None
) -> tuple[int, str]:
    first = chosen[0]
    sw = f"{where}/lanes/laneSection[{first.index}]"
    if lane is None:
        right = sorted((i for i in first.lanes if i < 0), reverse=True)
        for i in right:
            if first.lanes[i].type in DRIVABLE:
                return i, first.lanes[i].type
        doc.fail(
            sw,
            "expected a drivable lane right of the reference line (types "
            f"{', '.join(sorted(DRIVABLE))}), got lanes "
            f"{', '.join(f'{i}:{first.lanes[i].type}' for i in right) or 'none'}",
        )
    if lane == 0:
        doc.fail(
            f"{sw}/center/lane[@id='0']",
            "expected a lane id other than 0 (the centre lane has no width)",
        )
    if lane not in first.lanes:
        ids = ", ".join(str(i) for i in sorted(first.lanes))
        doc.fail(
            f"{sw}/lane[@id='{lane}']",
            f"expected one of the lane ids {ids} at s {first.s:.6g}, got {lane}",
        )
    return lane, first.lanes[lane].type


def _lane_through(doc: XmlFile, where: str, chosen: list[LaneSection], first: int) -> list[int]:
    """The lane's id in each chosen section: from one section to the next along the lane's
    successor link, else the next section's lane whose predecessor link names it, else the
    same id.  A link to the other side of the reference line is refused."""
    ids = [first]
    for prev, sec in itertools.pairwise(chosen):
        cur = ids[-1]
        lane = prev.lanes.get(cur)
        nxt = lane.successor if lane is not None else None
        if nxt is None:
            back = [i for i, ln in sec.lanes.items() if ln.predecessor == cur]
            nxt = back[0] if len(back) == 1 else cur
        if nxt == 0 or (nxt > 0) != (cur > 0):
            doc.fail(
                f"{where}/lanes/laneSection[{prev.index}]/lane[@id='{cur}']/link/successor",
                f"expected a lane on the same side of the reference line, got {nxt}",
            )
        ids.append(nxt)
    return ids


def _check_lane(
    doc: XmlFile, where: str, chosen: list[LaneSection], ids: list[int], lo: float, hi: float
) -> None:
    for sec, lane in zip(chosen, ids, strict=True):
        sw = f"{where}/lanes/laneSection[{sec.index}]"
        ln = sec.lanes.get(lane)
        if ln is None or not sec.between(lane):
            missing = (
                lane
                if ln is None
                else next(
                    i
                    for i in range(1 if lane > 0 else -1, lane, 1 if lane > 0 else -1)
                    if i not in sec.lanes
                )
            )
            doc.fail(
                sw,
                f"expected lane {missing} from s {lo:.6g} to {hi:.6g}, but the lane "
                f"ends at s {sec.s:.6g} (choose s_end <= {sec.s:.6g} or another lane)",
            )
        if ln.type not in DRIVABLE:
            doc.fail(
                f"{sw}/lane[@id='{lane}']@type",
                f"expected a drivable lane type ({', '.join(sorted(DRIVABLE))}), got {ln.type!r}",
            )
        for inner in sec.between(lane):
            if inner.width.starts.size == 0:
                doc.fail(
                    f"{sw}/lane[@id='{inner.id}']",
                    "expected width records (border records are not supported), got none",
                )


def _check_centre(
    doc: XmlFile,
    where: str,
    plan: PlanView,
    offset: LaneOffsetFn,
    lane: int,
    lo: float,
    hi: float,
    breaks: list[float],
) -> None:
    """The lane keeps a width, its centre stays on the near side of the reference line's
    centre of curvature, and it does not jump at a boundary."""
    n = max(2, math.ceil((hi - lo) / 0.25) + 1)
    inner = np.array(sorted(b for b in set(breaks) if lo < b < hi), dtype=np.float64)
    grid = np.unique(np.concatenate([np.linspace(lo, hi, n), inner]))
    width = offset.width(grid)
    narrow = np.nonzero(width < MIN_WIDTH_M)[0]
    if narrow.size:
        s = grid[narrow[0]]
        doc.fail(
            f"{where}/lanes",
            f"expected lane {lane} at least {MIN_WIDTH_M} m wide from "
            f"s {lo:.6g} to {hi:.6g}, but it ends at s {s:.6g} (width {width[narrow[0]]:.3g}"
            f" m; choose s_end <= {s:.6g})",
        )
    c = centre_at(plan, offset, grid)
    cusp = np.nonzero(~np.isfinite(c.speed) | (c.along <= 0.0))[0]
    if cusp.size:
        doc.fail(
            where,
            f"expected lane {lane}'s offset within the reference line's radius of "
            f"curvature, got a cusp at s {grid[cusp[0]]:.6g}",
        )
    if inner.size:
        left = centre_at(plan, offset, inner, left=True)
        right = centre_at(plan, offset, inner)
        jump = np.hypot(left.x - right.x, left.y - right.y)
        bad = np.nonzero(jump > GAP_M)[0]
        if bad.size:
            i = bad[0]
            doc.fail(
                f"{where}/lanes",
                f"expected lane {lane}'s centre continuous (jumps at "
                f"most {GAP_M} m), got a jump of {jump[i]:.4g} m at s {inner[i]:.6g}",
            )
