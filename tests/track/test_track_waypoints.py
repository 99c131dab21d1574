"""Waypoint tracks: the CSV, its checks (one line each), the C2 spline and the shipped exit."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hilbench.errors import ConfigError, ScenarioError
from hilbench.scenario.load import SCENARIOS_DIR, dump_scenario, load_scenario, scenario_from_text
from hilbench.scenario.waypoints import read_waypoints
from hilbench.track import make_track
from hilbench.track.waypoints import WaypointTrack


def _scenario(tmp_path: Path, csv: str, name: str = "p.csv") -> Path:
    (tmp_path / name).write_text(csv, encoding="utf-8")
    p = tmp_path / "s.yaml"
    p.write_text(f"track: {{kind: waypoints, waypoints_file: {name}}}\n", encoding="utf-8")
    return p


def _arc(n: int = 40, radius: float = 100.0) -> str:
    s = np.linspace(0.0, 60.0, n)
    return "x,y\n" + "".join(
        f"{radius * np.sin(t / radius):.6f},{radius * (1 - np.cos(t / radius)):.6f}\n" for t in s
    )


def test_points_load_inline_and_the_spline_is_c2_with_curvature(tmp_path: Path) -> None:
    scn = load_scenario(_scenario(tmp_path, _arc()))
    assert scn.track.waypoints is not None and len(scn.track.waypoints) == 40
    t = make_track(scn.track, speed_mps=20.0, mu=0.85)
    assert isinstance(t, WaypointTrack)
    pts = np.asarray(scn.track.waypoints)
    np.testing.assert_allclose(t.y(pts[:, 0]), pts[:, 1], atol=1e-9)  # through the points
    xs = np.linspace(t.x_start, t.x_end, 20001)
    k = t.curvature(xs)
    inner = (xs > 10) & (xs < 45)
    np.testing.assert_allclose(k[inner], 1 / 100.0, rtol=0.02)  # the circle's curvature
    assert np.max(np.abs(np.diff(k))) < 1e-4  # continuous curvature (C2)
    _, h, c = t.reference(np.array([t.x_start - 5.0, t.x_end + 5.0]))
    assert c.tolist() == [0.0, 0.0]  # straight beyond the ends, joined at y'' = 0
    assert h[1] == pytest.approx(float(t.heading(t.x_end)))
    # the resolved scenario carries the points: it loads back equal without the file
    (tmp_path / "p.csv").unlink()
    again = scenario_from_text(dump_scenario(scn), source="dumped")
    assert again == scn


def test_smoothing_spline_leaves_noisy_points(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    x = np.linspace(0, 100, 101)
    pts = [[float(a), float(0.02 * rng.standard_normal())] for a in x]
    rough = WaypointTrack(pts)
    smooth = WaypointTrack(pts, smoothing=10.0)
    xs = np.linspace(0, 100, 5001)
    assert np.max(np.abs(smooth.curvature(xs))) < 0.2 * np.max(np.abs(rough.curvature(xs)))


@pytest.mark.parametrize(
    ("csv", "want"),
    [
        ("x,y\n0,0\n1,0\n2,0\n", "expected at least 4 points, got 3"),
        ("0,0\n1,0\n2,nan\n3,0\n", "line 3: expected finite numbers"),
        ("0,0\n1,0\n1,0\n3,0\n", "line 3: expected a new point, got a duplicate"),
        ("0,0\n2,0\n1,0.1\n3,0\n", "line 3: expected x increasing"),
        ("0,0\n1,0\n2,0\n3,1.19\n4,1.19\n", "line 3: expected a turn of at most 45 deg"),
        ("0,0\n1,0\n1.1,2\n3,3\n", "line 3: expected a segment heading within +-60 deg"),
        ("0,0\n1,0,3\n2,0\n3,0\n", "line 2: expected 2 numbers (x, y[, speed]), got 3"),
        ("0,0\n1,0\n2,0\n3,0,4,5\n", "line 4: expected x,y or x,y,speed"),
        ("0,0,10\n1,0,0\n2,0,10\n3,0,10\n", "line 2: expected a speed > 0"),
    ],
)
def test_bad_waypoint_files_are_one_line(tmp_path: Path, csv: str, want: str) -> None:
    p = _scenario(tmp_path, csv)
    with pytest.raises(ScenarioError) as err:
        load_scenario(p)
    msg = str(err.value)
    assert "\n" not in msg
    assert msg.startswith(f"{tmp_path / 'p.csv'}: track.waypoints_file: "), msg
    assert want in msg, msg


def test_waypoints_file_is_confined_like_a_trace(tmp_path: Path) -> None:
    inner = tmp_path / "inner"
    inner.mkdir()
    (tmp_path / "p.csv").write_text(_arc(), encoding="utf-8")
    s = inner / "s.yaml"
    s.write_text("track: {kind: waypoints, waypoints_file: ../p.csv}\n", encoding="utf-8")
    with pytest.raises(ScenarioError) as err:
        load_scenario(s)
    assert "track.waypoints_file: expected a path inside" in str(err.value)
    with pytest.raises(ScenarioError) as err:
        scenario_from_text("track: {kind: waypoints}\n", source="s")
    assert "needs waypoints_file" in str(err.value)


def test_a_scenario_from_text_without_the_points_is_a_config_error() -> None:
    scn = scenario_from_text("track: {kind: waypoints, waypoints_file: x.csv}\n", source="s")
    with pytest.raises(ConfigError, match="load the scenario file"):
        make_track(scn.track, speed_mps=20.0, mu=0.85)


def test_shipped_motorway_exit_is_a_clothoid_exit() -> None:
    rows = read_waypoints(SCENARIOS_DIR / "paths" / "motorway-exit.csv")
    t = WaypointTrack(rows)
    xs = np.linspace(t.x_start, t.x_end, 40001)
    k = t.curvature(xs)
    assert float(np.min(k)) == pytest.approx(-1 / 250, rel=0.03)  # the R 250 m arc
    assert float(np.max(np.abs(k))) <= 1 / 250 * 1.03
    assert np.all(np.abs(k[xs < -1.0]) < 1e-4)  # the motorway lane before the exit
    # the first clothoid: curvature grows linearly with arc length (~x) over its first 60 m
    sel = (xs > 5) & (xs < 60)
    slope, icpt = np.polyfit(xs[sel], k[sel], 1)
    assert np.max(np.abs(np.polyval([slope, icpt], xs[sel]) - k[sel])) < 2e-4
    assert slope == pytest.approx(-1 / 250 / 80, rel=0.1)
