"""LiveMonitor on a real short bench run: its figures against bus.log, trace.csv, vcu.csv and
metrics.json, and the incremental reading (offsets, partial lines, rewrites, bad lines)."""

from __future__ import annotations

import csv
import json
import math
import random
import shutil
from collections import Counter
from pathlib import Path

import cantools
import numpy as np
import pytest
from cantools.database.can import Database

from hilbench.bus.codec import DEFAULT_DBC
from hilbench.live import LiveMonitor, LiveSnapshot
from hilbench.nodes import run_bench
from hilbench.scenario import Scenario, load_scenario

#: 100 periods of the paper's MPC at 200 km/h with Gaussian delay peak 3 Ts: the car reaches
#: the lane change (non-zero lateral error) and the mailbox overwrites commands.
SCENARIO = """\
name: live
seed: 3
speed_kmh: 200.0
ts_s: 0.02
duration_s: 2.0
controller: {kind: mpc}
delay: {kind: gaussian, peak_ts: 3}
clock: {mode: lockstep}
"""


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Scenario, dict[str, object]]:
    base = tmp_path_factory.mktemp("live")
    path = base / "live.yaml"
    path.write_text(SCENARIO, encoding="utf-8")
    scn = load_scenario(path)
    res = run_bench(scn, out_dir=base / "run", base_dir=base, interface="virtual")
    return res.out_dir, scn, res.metrics


def _db() -> Database:
    db = cantools.database.load_file(str(DEFAULT_DBC))
    assert isinstance(db, Database)
    return db


def _frames(log: Path) -> list[tuple[str, dict[str, float]]]:
    """(name, signals) of every line, decoded with cantools alone (no hilbench code)."""
    db = _db()
    out = []
    for line in log.read_text().splitlines():
        ident, data = line.split()[2].split("#", 1)
        payload = bytes.fromhex(data[2:] if data.startswith("#") else data)
        msg = db.get_message_by_frame_id(int(ident, 16))
        values = msg.decode(payload, decode_choices=False)
        assert isinstance(values, dict)
        out.append(
            (msg.name, {k: float(v) for k, v in values.items() if isinstance(v, int | float)})
        )
    return out


def _stable(s: LiveSnapshot) -> dict[str, object]:
    """The snapshot without its wall-clock parts."""
    d = s.to_dict()
    for key in ("wall_s", "frames_wall_hz", "caught_up", "pending_bytes", "by_name"):
        d.pop(key)
    d["totals"] = {n: r.total for n, r in s.by_name.items()}
    return d


def test_figures_match_the_log_and_the_metrics(
    run: tuple[Path, Scenario, dict[str, object]],
) -> None:
    out, scn, metrics = run
    monitor = LiveMonitor(out, scn)
    snap = monitor.poll()
    frames = _frames(out / "bus.log")
    bus = metrics["bus"]
    assert isinstance(bus, dict)
    # frame counts per ID: a plain count of the log's lines, and what the decoder found
    counts = Counter(name for name, _ in frames)
    assert {n: r.total for n, r in snap.by_name.items()} == dict(counts) == bus["frames_by_name"]
    assert snap.frames == len(frames) == bus["frames"]
    assert snap.foreign == snap.malformed == snap.crc_errors == snap.counter_errors == 0
    # delays: exactly the GW_Diag ones, in ms
    diag = [v["Delay"] * 1e-3 for n, v in frames if n == "GW_Diag"]
    assert snap.delays == len(diag) == 100
    assert snap.recent_delays_ms == pytest.approx(diag[-10:], abs=1e-9)
    assert snap.delay_ms == pytest.approx(diag[-1]) and snap.max_delay_ms == pytest.approx(
        max(diag)
    )
    # latch overwrites: the metrics' count (and the raw sum of Overwritten)
    raw = sum(int(v["Overwritten"]) for n, v in frames if n == "SBW_StatusMailbox")
    assert snap.overwritten == metrics["overwritten_commands"] == raw
    assert snap.overwritten > 0 and snap.latches == counts["SBW_Status"]
    # state: the trace's last row; max |e_y| the metrics' peak
    with (out / "trace.csv").open() as fh:
        last = list(csv.DictReader(fh))[-1]
    assert snap.k == int(last["k"]) == 99
    assert snap.sim_time_s == pytest.approx(float(last["t"]))
    assert snap.speed_mps == pytest.approx(float(last["vx"]), abs=1e-5)
    assert snap.speed_kmh == pytest.approx(200.0, abs=1.0)
    assert snap.lateral_error_m == pytest.approx(float(last["e_y"]), abs=1e-5)
    # progress along the path: the trace's foot point s, from the run's start
    assert snap.s_m == pytest.approx(float(last["s"]) - monitor.track.s_start, abs=1e-3)
    assert snap.s_m is not None and snap.s_m > 100.0
    assert snap.path_length_m == pytest.approx(monitor.track.s_end - monitor.track.s_start)
    assert (snap.lap, snap.laps) == (1, 1)
    tracking = metrics["tracking_error_m"]
    assert isinstance(tracking, dict)
    assert snap.max_abs_lateral_error_m == pytest.approx(tracking["peak"], abs=1e-6)
    assert snap.max_abs_lateral_error_m is not None and snap.max_abs_lateral_error_m > 0.01
    # solver: vcu.csv
    with (out / "vcu.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    solve = sorted(float(r["solve_ms"]) for r in rows)
    assert snap.solves == len(rows) == 100
    assert snap.solve_ms_last == float(rows[-1]["solve_ms"])
    assert snap.solve_ms_p99 == solve[math.ceil(0.99 * len(solve)) - 1]
    assert snap.solver_failures == metrics["solver_failures"]
    # deadline misses (lockstep: none) and the end of the run
    assert snap.deadline_misses == metrics["deadline_misses"] == 0
    assert set(snap.deadline_misses_by_node) == {"VCU", "GW", "SBW"}
    assert snap.stopped and snap.caught_up and snap.pending_bytes == 0
    # per simulated second: one state sample per Ts, a heartbeat every 25 periods
    assert snap.by_name["VEH_Stamp"].sim_hz == pytest.approx(1 / scn.ts_s)
    assert snap.by_name["HB_VCU"].sim_hz == pytest.approx(2.0)
    assert snap.frames_sim_hz == pytest.approx(sum(r.sim_hz for r in snap.by_name.values()))
    json.dumps(snap.to_dict())  # JSON-ready


def test_reading_in_pieces_gives_the_same_figures(
    run: tuple[Path, Scenario, dict[str, object]], tmp_path: Path
) -> None:
    """The log (and vcu.csv) appended in random pieces, cut mid-line: same end result."""
    out, scn, _ = run
    whole = LiveMonitor(out, scn).poll()
    live = tmp_path / "growing"
    live.mkdir()
    logs = {name: (out / name).read_bytes() for name in ("bus.log", "vcu.csv")}
    monitor = LiveMonitor(live, scn)
    first = monitor.poll()
    assert not first.log_exists and first.frames == 0 and first.k is None
    assert first.delay_ms is None and first.solve_ms_last is None and not first.stopped
    rng = random.Random(8)
    pos = dict.fromkeys(logs, 0)
    mid_line = 0
    while any(pos[n] < len(logs[n]) for n in logs):
        for name, data in logs.items():
            step = rng.randint(1, 3000)
            with (live / name).open("ab") as fh:
                fh.write(data[pos[name] : pos[name] + step])
            pos[name] = min(len(data), pos[name] + step)
        snap = monitor.poll()
        done = logs["bus.log"][: pos["bus.log"]]
        assert snap.frames == done.count(b"\n")
        assert snap.pending_bytes == len(done) - (done.rfind(b"\n") + 1)
        mid_line += snap.pending_bytes > 0
    assert mid_line > 0  # some polls did see half a line
    assert _stable(snap) == _stable(whole)


def test_a_partial_last_line_waits_for_its_newline(
    run: tuple[Path, Scenario, dict[str, object]], tmp_path: Path
) -> None:
    out, scn, _ = run
    lines = (out / "bus.log").read_text().splitlines(keepends=True)
    log = tmp_path / "bus.log"
    log.write_text("".join(lines[:10]) + lines[10][:17])
    monitor = LiveMonitor(tmp_path, scn)
    snap = monitor.poll()
    assert snap.frames == 10 and snap.pending_bytes == 17 and snap.malformed == 0
    with log.open("a") as fh:
        fh.write(lines[10][17:])
    snap = monitor.poll()
    assert snap.frames == 11 and snap.pending_bytes == 0 and snap.malformed == 0


def test_foreign_and_malformed_lines_are_counted(
    run: tuple[Path, Scenario, dict[str, object]], tmp_path: Path
) -> None:
    out, scn, _ = run
    shutil.copy(out / "bus.log", tmp_path / "bus.log")
    clean = LiveMonitor(tmp_path, scn).poll()
    with (tmp_path / "bus.log").open("a") as fh:
        fh.write("(1700000009.000000) vcan0 18FF1234#010203\n")  # extended, not ours
        fh.write("(1700000009.000001) vcan0 321#R2\n")  # remote frame
        fh.write("not a candump line\n")
        fh.write("(1700000009.000002) vcan0 300#0102\n")  # GW_Diag, 2 bytes instead of 8
        fh.write("(1700000009.000003) vcan0 300#00000000000000FF\n")  # GW_Diag, bad CRC
        fh.write("\n")
    snap = LiveMonitor(tmp_path, scn).poll()
    assert snap.frames == clean.frames + 5
    assert (snap.foreign, snap.malformed, snap.crc_errors) == (2, 2, 1)
    assert snap.by_name["GW_Diag"].total == clean.by_name["GW_Diag"].total + 1
    assert snap.delays == clean.delays and snap.recent_delays_ms == clean.recent_delays_ms


def test_wall_rates_over_the_window(
    run: tuple[Path, Scenario, dict[str, object]], tmp_path: Path
) -> None:
    """Frames per wall second from the injected clock; the backlog is not counted; after the
    STOP tick the rates stay those of the run's last window."""
    out, scn, _ = run
    lines = (out / "bus.log").read_text().splitlines(keepends=True)
    now = [0.0]
    monitor = LiveMonitor(tmp_path, scn, window_s=2.0, clock=lambda: now[0])
    log = tmp_path / "bus.log"
    log.write_text("".join(lines[:100]))
    assert monitor.poll().frames_wall_hz == 0.0  # backlog
    pieces = (lines[100:400], lines[400:700], lines[700:1000])
    for piece in pieces:
        now[0] += 1.0
        with log.open("a") as fh:
            fh.write("".join(piece))
        snap = monitor.poll()
    # the window (2 s) holds the last two pieces
    assert snap.frames_wall_hz == pytest.approx(600 / 2.0)
    db = _db()
    names = Counter(
        db.get_message_by_frame_id(int(ln.split()[2].split("#")[0], 16)).name
        for ln in lines[400:1000]
    )
    assert snap.by_name["VEH_Stamp"].wall_hz == pytest.approx(names["VEH_Stamp"] / 2.0)
    now[0] += 1.0
    with log.open("a") as fh:
        fh.write("".join(lines[1000:]))
    snap = monitor.poll()
    assert snap.stopped
    stopped_rate = snap.frames_wall_hz
    assert stopped_rate == pytest.approx((300 + len(lines) - 1000) / 2.0)
    now[0] += 60.0
    assert monitor.poll().frames_wall_hz == stopped_rate


def test_a_poll_reads_at_most_max_read_bytes(
    run: tuple[Path, Scenario, dict[str, object]],
) -> None:
    out, scn, _ = run
    whole = LiveMonitor(out, scn).poll()
    monitor = LiveMonitor(out, scn, max_read_bytes=4096)
    polls = [monitor.poll()]
    while not polls[-1].caught_up:
        polls.append(monitor.poll())
    size = (out / "bus.log").stat().st_size
    assert len(polls) == math.ceil(size / 4096)
    assert not polls[0].caught_up
    assert polls[0].frames == (out / "bus.log").read_bytes()[:4096].count(b"\n")
    assert _stable(polls[-1]) == _stable(whole)


def test_a_rewritten_log_starts_over(
    run: tuple[Path, Scenario, dict[str, object]], tmp_path: Path
) -> None:
    out, scn, _ = run
    lines = (out / "bus.log").read_text().splitlines(keepends=True)
    log = tmp_path / "bus.log"
    log.write_text("".join(lines))
    monitor = LiveMonitor(tmp_path, scn)
    assert monitor.poll().stopped
    log.write_text("".join(lines[:200]))  # a new run in the same directory
    snap = monitor.poll()
    assert snap.frames == 200 and not snap.stopped
    assert sum(r.total for r in snap.by_name.values()) == 200


def test_the_view_shows_the_progress_along_the_path(
    run: tuple[Path, Scenario, dict[str, object]],
) -> None:
    import dataclasses

    from hilbench.cli.live import _progress, _values

    out, scn, _ = run
    snap = LiveMonitor(out, scn).poll()
    assert dict(_values(snap))["along the path"] == _progress(snap)
    assert _progress(dataclasses.replace(snap, s_m=None)) == "-"
    half = dataclasses.replace(snap, s_m=250.0, path_length_m=1000.0)
    assert _progress(half) == "s 250.0 of 1000.0 m (25.0 %)"
    # a circuit of two laps, in its second
    laps = dataclasses.replace(snap, s_m=1500.0, path_length_m=2000.0, lap=2, laps=2)
    assert _progress(laps) == "s 1500.0 of 2000.0 m (75.0 %)  lap 2 of 2"


def test_the_plane_view_draws_the_road_and_the_driven_path(
    run: tuple[Path, Scenario, dict[str, object]],
) -> None:
    out, scn, _ = run
    plane = LiveMonitor(out, scn).poll().plane
    assert plane is not None
    kinds = "".join(plane.styles)
    assert kinds.count("v") == 1 and kinds.count("d") >= 10
    # the vehicle stays near its road: at 200 km/h with delay it leaves it by tens of cm at
    # the lane change, a cell at the flat road's lateral stretch; so within one cell of it
    from hilbench.live.plane import PlaneMap
    from hilbench.track import make_track
    from hilbench.vehicle import VehicleParams

    mu = VehicleParams.from_config(scn.vehicle).mu
    road = PlaneMap(make_track(scn.track, speed_mps=scn.vx_mps, mu=mu)).view().styles
    for r, row in enumerate(plane.styles):
        for c, k in enumerate(row):
            if k in "dv":
                near = [road[q][c] for q in range(max(0, r - 1), min(len(road), r + 2))]
                assert "r" in near, (r, c)


def test_the_bus_load_and_the_target_angle_latency_match_the_log(
    run: tuple[Path, Scenario, dict[str, object]],
) -> None:
    """The load equals ``hilbench busload bus.log`` at the DBC's rates in 100 ms intervals;
    the latency of each fresh applied command is the mailbox arrival minus the echoed send
    stamp, decoded here with cantools alone."""
    from hilbench.cli.live_network import network_rows
    from hilbench.network.busload import log_busload

    out, scn, _ = run
    snap = LiveMonitor(out, scn).poll()
    net = snap.network
    assert net is not None and (net.bitrate, net.data_bitrate) == (500_000, 2_000_000)
    ref = log_busload(out / "bus.log", bitrate=500_000, data_bitrate=2_000_000, interval_ms=100)
    assert net.load_mean == pytest.approx(ref.load_mean, rel=1e-12)
    assert net.load_max == pytest.approx(ref.load_max, rel=1e-12)
    assert net.load_last == pytest.approx(ref.intervals[-2], rel=1e-12)
    assert 0.05 < ref.load_mean < 0.5
    lat, status = [], None
    echo: dict[float, float] = {}
    for name, v in _frames(out / "bus.log"):
        if name == "SBW_Status":
            status = v
        elif name == "SBW_StatusEcho":
            echo[v["AliveCounter"]] = v["SentEcho"]
        elif name == "SBW_StatusMailbox" and status and status["Fresh"] and not status["NoCommand"]:
            lat.append(1e-3 * (v["ArrivalTime"] - echo[v["AliveCounter"]]))
    assert net.latencies == len(lat) > 50
    assert net.latency_max_ms == pytest.approx(max(lat), abs=1e-9)
    assert net.latency_p50_ms == pytest.approx(float(np.quantile(lat, 0.5)), abs=1e-9)
    assert net.latency_p99_ms == pytest.approx(float(np.quantile(lat, 0.99)), abs=1e-9)
    assert sum(net.hist) == len(lat) and len(net.hist) == 24
    rows = dict(network_rows(net))
    assert rows["bus load"].endswith("100 ms windows at 500 kbit/s / 2 Mbit/s)")
    assert f"({len(lat)} applied)" in rows["target angle latency"]
