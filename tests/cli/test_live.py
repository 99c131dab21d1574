"""The live view of ``hilbench run`` (a recording rich console), ``--json``, ``--quiet``, a
console that is not a terminal, and ``hilbench watch``."""

from __future__ import annotations

import dataclasses
import io
import json
import re
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest
from rich.console import Console
from typer.testing import CliRunner

import hilbench.cli.live
import hilbench.cli.run
from hilbench.cli.app import app
from hilbench.cli.live import render
from hilbench.live import LiveMonitor, LiveSnapshot
from hilbench.scenario import load_scenario
from tests.chromium import pixels, screenshot

#: 100 periods (2 s) at 200 km/h, Gaussian delay peak 3 Ts: the lane change starts, the
#: mailbox overwrites commands.
SCENARIO = """\
name: live-cli
seed: 3
speed_kmh: 200.0
ts_s: 0.02
duration_s: 2.0
controller: {kind: mpc}
delay: {kind: gaussian, peak_ts: 3}
clock: {mode: lockstep}
"""

LABELS = (
    "sim time",
    "speed",
    "lateral error",
    "delay",
    "recent delays",
    "overwritten at latch",
    "deadline misses",
    "solver time",
    "frames",
    "bad frames",
    "bus load",
    "target angle latency",
    "distribution",
    "wall/s",
    "sim/s",
)


@pytest.fixture
def scenario(tmp_path: Path) -> Path:
    path = tmp_path / "live.yaml"
    path.write_text(SCENARIO, encoding="utf-8")
    return path


@pytest.fixture(autouse=True)
def no_thread_left() -> Iterator[None]:
    yield
    assert not [t for t in threading.enumerate() if t.name.startswith("hilbench-")]


def recording(monkeypatch: pytest.MonkeyPatch, terminal: bool) -> Console:
    con = Console(record=True, width=120, force_terminal=terminal, file=io.StringIO())
    monkeypatch.setattr(hilbench.cli.run, "console", con)
    monkeypatch.setattr(hilbench.cli.live, "out_console", con)
    return con


def bench(scenario: Path, out: Path, *extra: str) -> tuple[int, str]:
    args = ["run", str(scenario), "-i", "virtual", "-o", str(out), *extra]
    res = CliRunner().invoke(app, args)
    return res.exit_code, res.stdout


def find(pattern: str, text: str) -> str:
    """Group 1 of ``pattern`` in ``text`` (the test fails if it is not there)."""
    m = re.search(pattern, text)
    assert m is not None, pattern
    return m.group(1)


def last_panel(text: str) -> str:
    """The last drawing of the live panel in the recorded text."""
    start = text.rindex("╭─ hilbench live")
    return text[start : text.index("╯", start) + 1]


def test_run_shows_every_field_live(
    scenario: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    con = recording(monkeypatch, terminal=True)
    code, _ = bench(scenario, tmp_path / "run")
    assert code == 0
    text = con.export_text()
    panel = last_panel(text)
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    for label in LABELS:
        assert label in panel, label
    assert "live-cli  interface virtual hilbench-" in panel and "clock lockstep" in panel
    assert "stopped (STOP tick)" in panel and "100/100 periods" in panel
    for name in metrics["bus"]["frames_by_name"]:
        assert name in panel
    assert re.search(r"sim time\s+1\.98 s\s+\(period 99\)", panel)
    kmh = float(find(r"speed\s+[\d.]+ m/s\s+([\d.]+) km/h", panel))
    assert 195.0 < kmh < 205.0
    ey_max = float(find(r"max \|e_y\| ([\d.]+) m", panel))
    assert ey_max == pytest.approx(metrics["tracking_error_m"]["peak"], abs=1e-3)
    recent = find(r"recent delays\s+([\d. ]+) ms", panel).split()
    assert len(recent) == 10 and all(0.0 <= float(d) <= 60.0 for d in recent)
    assert re.search(rf"overwritten at latch\s+{metrics['overwritten_commands']}\s", panel)
    assert re.search(r"deadline misses\s+0\s", panel)
    assert re.search(r"solver time\s+last [\d.]+ ms\s+p99 [\d.]+ ms", panel)
    assert re.search(rf"frames\s+{metrics['bus']['frames']} total", panel)
    assert re.search(r"VEH_Stamp\s+\d+\s+50\s+100\b", panel)  # 50 per simulated second
    # the plane view: its legend and the vehicle's marker, with Braille dots of the road
    assert re.search(
        r"plane view \(\d+ m across(, lateral x \d+)?; grey road, green driven\)", panel
    )
    assert panel.count("\u25cf") == 1 and any(0x2800 < ord(ch) <= 0x28FF for ch in panel)
    # the panel, then the metrics table and the run directory
    assert text.index("tracking error") > text.rindex("╭─ hilbench live")
    assert "run directory:" in text


def test_json_prints_only_the_metrics(
    scenario: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    con = recording(monkeypatch, terminal=True)
    code, stdout = bench(scenario, tmp_path / "run", "--json")
    assert code == 0
    assert json.loads(stdout)["bus"]["frames"] > 0
    assert con.export_text() == ""


def test_quiet_shows_no_panel(
    scenario: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    con = recording(monkeypatch, terminal=True)
    code, stdout = bench(scenario, tmp_path / "run", "--quiet")
    assert code == 0
    assert stdout == "" and con.export_text() == ""
    assert (tmp_path / "run" / "metrics.json").is_file()


def test_not_a_terminal_gets_the_table_and_no_panel(
    scenario: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    con = recording(monkeypatch, terminal=False)
    code, _ = bench(scenario, tmp_path / "run")
    assert code == 0
    assert isinstance(con.file, io.StringIO)
    raw = con.file.getvalue()
    assert "tracking error" in raw and "run directory:" in raw
    assert "hilbench live" not in raw and "\x1b" not in raw


def test_watch_a_finished_run(
    scenario: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    assert bench(scenario, tmp_path / "run", "--quiet")[0] == 0
    con = recording(monkeypatch, terminal=False)
    res = CliRunner().invoke(app, ["watch", str(tmp_path / "run")])
    assert res.exit_code == 0, res.output
    panel = last_panel(con.export_text())
    for label in LABELS:
        assert label in panel, label
    assert "stopped (STOP tick)" in panel and "100/100 periods" in panel
    res = CliRunner().invoke(app, ["watch", str(tmp_path / "run"), "--once", "--json"])
    assert res.exit_code == 0
    snap = json.loads(res.stdout)
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert snap["frames"] == metrics["bus"]["frames"] and snap["stopped"]
    assert snap["overwritten"] == metrics["overwritten_commands"]
    res = CliRunner().invoke(app, ["watch", str(tmp_path / "nowhere")])
    assert res.exit_code == 2 and "no such run directory" in res.output


def test_watch_live_on_a_terminal(
    scenario: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """On a terminal, watch draws live and ends by itself at the STOP tick."""
    assert bench(scenario, tmp_path / "run", "--quiet")[0] == 0
    con = recording(monkeypatch, terminal=True)
    res = CliRunner().invoke(app, ["watch", str(tmp_path / "run")])
    assert res.exit_code == 0, res.output
    panel = last_panel(con.export_text())
    assert "stopped (STOP tick)" in panel and "overwritten at latch" in panel


def test_render_before_the_log_exists(scenario: Path, tmp_path: Path) -> None:
    snap = LiveMonitor(tmp_path / "none", load_scenario(scenario)).poll()
    for width in (120, 60):
        con = Console(record=True, width=width, force_terminal=True, file=io.StringIO())
        con.print(render(snap, periods=(0, 100)))
        text = con.export_text()
        assert ("waiting for bus.log" in text or width < 80) and "0/100 periods" in text
        assert text.count("wall/s") == 1  # no frames yet: one column group
        assert re.search(r"sim time\s+-\s+\(period -\)", text)
        assert max(len(line) for line in text.splitlines()) <= width


@pytest.mark.slow
def test_a_finished_run_shows_a_full_bar_and_a_stopped_wall_clock(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """duration_s null: the bar's total is the track's upper bound while running; once the
    STOP tick is read, the periods run are all of it, and the wall clock stops counting."""
    path = tmp_path / "open.yaml"
    path.write_text(SCENARIO.replace("duration_s: 2.0", "duration_s: null"), encoding="utf-8")
    assert bench(path, tmp_path / "run", "--quiet")[0] == 0
    scn = load_scenario(path)
    t = [0.0]
    mon = LiveMonitor(tmp_path / "run", scn, clock=lambda: t[0])
    upper = mon.expected_periods
    t[0] = 5.0
    snap = mon.poll()
    assert snap.stopped and snap.caught_up and snap.k is not None
    assert upper is not None and upper > snap.k + 1  # the bound is above what ran
    t[0] = 60.0
    later = mon.poll()
    assert later.wall_s == snap.wall_s == 5.0
    con = Console(record=True, width=120, force_terminal=True, file=io.StringIO())
    con.print(render(later, periods=(snap.k + 1, upper)))
    text = con.export_text()
    ran = snap.k + 1
    assert f"{ran}/{ran} periods" in text and "5.0 s wall" in text


def _bar_html(snap: LiveSnapshot, periods: tuple[int, int | None], path: Path) -> str:
    con = Console(record=True, width=120, force_terminal=True, file=io.StringIO())
    con.print(render(snap, interface="virtual", periods=periods))
    text = con.export_text(clear=False)
    path.write_text(con.export_html(inline_styles=True), encoding="utf-8")
    return text


#: rich's default theme: a finished bar, the filled part of a running bar, the empty rest
BAR_FINISHED, BAR_COMPLETE = (114, 156, 31), (249, 38, 114)


@pytest.mark.slow
def test_live_view_screenshot_full_bar_and_stopped_clock(
    tmp_path: Path, shots: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The live panel as the user sees it (rich's HTML export, shot in headless Chromium): a
    finished run with duration_s null shows a full bar in the finished colour and a wall clock
    that stopped at STOP; the same run while running (the control) shows a part-filled bar."""
    path = tmp_path / "open.yaml"
    path.write_text(SCENARIO.replace("duration_s: 2.0", "duration_s: null"), encoding="utf-8")
    assert bench(path, tmp_path / "run", "--quiet")[0] == 0
    t = [0.0]
    mon = LiveMonitor(tmp_path / "run", load_scenario(path), clock=lambda: t[0])
    upper = mon.expected_periods
    t[0] = 5.0
    snap = mon.poll()
    t[0] = 60.0
    done = mon.poll()
    assert snap.k is not None and upper is not None and upper > snap.k + 1
    ran = snap.k + 1
    text = _bar_html(done, (ran, upper), shots / "live-stopped.html")
    assert f"{ran}/{ran} periods" in text and "5.0 s wall" in text and "stopped (STOP tick)" in text
    running = dataclasses.replace(done, stopped=False)
    rtext = _bar_html(running, (ran, upper), shots / "live-running.html")
    assert f"{ran}/{upper} periods" in rtext and "running" in rtext

    stopped_png = screenshot(
        shots / "live-stopped.html", shots / "live-stopped.png", width=1280, height=480
    )
    running_png = screenshot(
        shots / "live-running.html", shots / "live-running.png", width=1280, height=480
    )
    for png in (stopped_png, running_png):
        assert png.stat().st_size > 10_000
    # the screenshot of the stopped run: the bar is drawn whole, in the finished colour
    assert pixels(stopped_png, BAR_FINISHED, tol=24) > 200
    assert pixels(stopped_png, BAR_COMPLETE, tol=24) == 0
    # the control: a running bar is drawn in the other colour (so the check above can fail)
    assert pixels(running_png, BAR_COMPLETE, tol=24) > 100
    assert pixels(running_png, BAR_FINISHED, tol=24) == 0
