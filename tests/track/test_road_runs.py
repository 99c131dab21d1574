"""The shipped roads driven closed loop (docs/roads.md, "Speeds driven on the shipped roads").

1. Every shipped road scenario (scenarios/roads/road-*.yaml) is driven to its end as shipped
   (the velodrome for one lap instead of two, to bound the CPU): ``complete`` and the run
   stops at the path's end.
2. MPC and UM-AMPC without delay track each road within 5 cm mean at 40, 60 and 80 km/h
   wherever the road's curvature allows the speed: v^2 max|k| of the whole path within the
   soft limit 0.9 mu g (mu of the scenario; the same margin as the followable DLC track).
   Each road is driven whole, to its end (the velodrome one lap: about 141,000 periods in
   all); the excluded pairs are asserted too, so the table in docs/roads.md cannot drift
   from what the test computes.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from hilbench.scenario.load import load_scenario
from hilbench.sim.runner import simulate
from hilbench.track import make_track

ROADS_DIR = Path(__file__).resolve().parents[2] / "scenarios" / "roads"
ROADS = ("a9", "circle", "curves", "e6mini", "velodrome")
SPEEDS_KMH = (40.0, 60.0, 80.0)
G = 9.81
MARGIN = 0.9

# the whole road at each speed (the velodrome one lap: the road itself, the scenario drives two)
WHOLE: dict[str, dict[str, object]] = {road: {} for road in ROADS}
WHOLE["velodrome"] = {"track.successors": 0}
# what the rule below gives (documented in docs/roads.md): the circle's lane centre (R 49.3 m)
# would need 10.0 m/s^2 at 80 km/h
EXCLUDED = {("circle", 80.0)}


def _scenario(road: str, overrides: dict[str, object] | None = None):  # type: ignore[no-untyped-def]
    return load_scenario(ROADS_DIR / f"road-{road}.yaml", overrides=overrides)


def _max_curvature(road: str, overrides: dict[str, object] | None = None) -> float:
    scn = _scenario(road, overrides)
    path = make_track(scn.track, speed_mps=scn.vx_mps, mu=scn.vehicle.mu)
    s = np.linspace(path.s_start, path.s_end, 40001)
    return float(np.max(np.abs(path.evaluate(s)[3])))


def _allowed(road: str, kmh: float) -> tuple[bool, float, float]:
    """(followable, a_y = v^2 max|k| in m/s^2, the limit 0.9 mu g)."""
    scn = _scenario(road)
    a_y = (kmh / 3.6) ** 2 * _max_curvature(road)
    limit = MARGIN * scn.vehicle.mu * G
    return a_y <= limit, a_y, limit


def test_the_excluded_pairs_are_those_the_curvature_rules_out() -> None:
    excluded = {(r, v) for r in ROADS for v in SPEEDS_KMH if not _allowed(r, v)[0]}
    assert excluded == EXCLUDED
    ok, a_y, limit = _allowed("circle", 80.0)
    assert not ok and a_y == pytest.approx(10.02, abs=0.02) and limit == pytest.approx(7.50, 0.01)


@pytest.mark.slow
@pytest.mark.parametrize("road", ROADS)
def test_shipped_road_scenario_driven_to_its_end(road: str) -> None:
    overrides: dict[str, object] = {"track.successors": 0} if road == "velodrome" else {}
    scn = _scenario(road, overrides)
    res = simulate(scn)
    m = res.metrics
    assert m["complete"] is True
    path = make_track(scn.track, speed_mps=scn.vx_mps, mu=scn.vehicle.mu)
    periods = (path.s_end - path.s_start) / scn.vx_mps / scn.ts_s
    assert m["samples"] == pytest.approx(periods, abs=3)
    e = m["tracking_error_m"]
    assert isinstance(e, dict) and e["mean"] < 0.05, e


CASES = [
    (road, kmh, kind)
    for road in ROADS
    for kmh in SPEEDS_KMH
    if (road, kmh) not in EXCLUDED
    for kind in ("mpc", "um-ampc")
]


@pytest.mark.slow
@pytest.mark.parametrize(("road", "kmh", "kind"), CASES)
def test_road_tracked_within_5_cm_without_delay(road: str, kmh: float, kind: str) -> None:
    overrides = {
        **WHOLE[road],
        "speed_kmh": kmh,
        "controller": {"kind": kind},
        "delay": {"kind": "none"},
    }
    scn = _scenario(road, overrides)
    m = simulate(scn).metrics
    assert m["complete"] is True
    path = make_track(scn.track, speed_mps=scn.vx_mps, mu=scn.vehicle.mu)
    periods = (path.s_end - path.s_start) / scn.vx_mps / scn.ts_s
    assert m["samples"] == pytest.approx(periods, abs=3)  # the whole road, to its end
    e = m["tracking_error_m"]
    assert isinstance(e, dict)
    assert math.isfinite(e["mean"]) and e["mean"] < 0.05, (road, kmh, kind, e)
    print(f"ROAD {road} {kmh:g} {kind} mean {e['mean'] * 100:.2f} cm peak {e['peak'] * 100:.2f} cm")
