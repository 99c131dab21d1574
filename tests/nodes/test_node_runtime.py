"""Node plumbing for speed and timing: partial decoding, the hybrid wait, realtime tuning."""

from __future__ import annotations

import ast
import gc
import json
import os
import time
from collections.abc import Iterator
from pathlib import Path

import can
import pytest

from hilbench.bus import ClockTick, Codec, GwDiag, VehPosition, VehStamp, open_bus
from hilbench.errors import ConfigError, NodeError
from hilbench.nodes import affinity, runtime
from hilbench.nodes.base import MISS_LOG, Node, Received
from hilbench.scenario import load_scenario
from tests.helpers import PAPER, ROOT


class _Partial(Node):
    decode_only = ("CLK_Tick",)


@pytest.fixture
def pair() -> Iterator[tuple[can.BusABC, can.BusABC]]:
    tx, rx = open_bus("virtual", "hilbench-test-node"), open_bus("virtual", "hilbench-test-node")
    yield tx, rx
    tx.shutdown()
    rx.shutdown()


def _frames() -> list[can.Message]:
    codec = Codec()
    good = [codec.encode(m) for m in (VehStamp(0.1, 0.0), ClockTick(1), VehPosition(1.0, 2.0))]
    short = can.Message(arbitration_id=good[0].arbitration_id, is_extended_id=False, data=b"\0")
    foreign = can.Message(arbitration_id=0x7FE, is_extended_id=False, data=b"\0")
    return [*good, short, foreign, codec.encode(GwDiag(1, 0.01))]


def _receive(node: Node, tx: can.BusABC, frames: list[can.Message]) -> list[Received]:
    for f in frames:
        tx.send(f)
    out = []
    while (rx := node.recv(0.05)) is not None:
        out.append(rx)
    return out


def test_decode_only_decodes_less_and_counts_the_same(
    pair: tuple[can.BusABC, can.BusABC],
) -> None:
    scn = load_scenario(PAPER)
    tx, rx = pair
    frames = _frames()
    full = Node(scn, rx)
    got_full = _receive(full, tx, frames)
    part = _Partial(scn, rx)
    got_part = _receive(part, tx, frames)
    assert [r.frame.arbitration_id for r in got_part] == [f.arbitration_id for f in frames]
    assert [type(r.msg).__name__ for r in got_part] == [
        "NoneType",
        "ClockTick",
        "NoneType",
        "NoneType",
        "NoneType",
        "NoneType",
    ]
    assert isinstance(got_full[0].msg, VehStamp) and isinstance(got_full[5].msg, GwDiag)
    for key in ("received", "foreign", "malformed"):
        assert getattr(part.stats, key) == getattr(full.stats, key), key
    assert (part.stats.foreign, part.stats.malformed) == (2, 1)


def test_wait_until_handles_frames_and_returns_at_the_deadline(
    pair: tuple[can.BusABC, can.BusABC],
) -> None:
    tx, rx = pair
    node = Node(load_scenario(PAPER), rx)
    node.spin_s = 0.002
    seen: list[int] = []
    tx.send(Codec().encode(ClockTick(7)))
    wall = time.time() + 0.03
    node.wait_until(wall, lambda r: seen.append(r.frame.arbitration_id))
    assert time.time() >= wall
    assert len(seen) == 1
    node.wait_until(time.time() - 1.0, lambda r: seen.append(0))  # past: returns at once
    assert len(seen) == 1


def test_wait_until_collects_garbage_when_there_is_slack(
    pair: tuple[can.BusABC, can.BusABC],
) -> None:
    node = Node(load_scenario(PAPER), pair[1])
    node.gc_every_s = 1.0
    node.wait_until(time.time() + 0.02, lambda r: None)
    assert node._gc_due > time.monotonic()  # collected once, next one a second later
    node.wait_until(time.time() + 0.02, lambda r: None)
    assert node.gc_max_s > 0.0


@pytest.fixture
def restore_gc() -> Iterator[None]:
    enabled = gc.isenabled()
    yield
    gc.unfreeze()
    if enabled:
        gc.enable()


def test_tune_realtime_falls_back_and_records_why(
    pair: tuple[can.BusABC, can.BusABC], monkeypatch: pytest.MonkeyPatch, restore_gc: None
) -> None:
    calls: list[tuple[int, int]] = []

    def refuse(pid: int, policy: int, param: os.sched_param) -> None:
        calls.append((policy, param.sched_priority))
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(os, "sched_setscheduler", refuse)
    monkeypatch.delenv("HILBENCH_RT", raising=False)
    monkeypatch.setenv("HILBENCH_RT_SPIN_US", "500")
    node = Node(load_scenario(PAPER), pair[1])
    report = runtime.tune_realtime(node, "gateway")
    assert calls == [(os.SCHED_FIFO, 80)]
    assert report["sched"] == "SCHED_OTHER" and "not permitted" in report["sched_refused"]
    assert node.spin_s == pytest.approx(500e-6) and node.gc_every_s == 1.0
    assert not gc.isenabled()
    rec = runtime.tune_realtime(Node(load_scenario(PAPER), pair[1]), "recorder")
    assert rec["sched"] == "SCHED_OTHER" and "sched_refused" not in rec
    assert len(calls) == 1  # the recorder is never made SCHED_FIFO


def test_tune_realtime_off_and_bad_spin(
    pair: tuple[can.BusABC, can.BusABC], monkeypatch: pytest.MonkeyPatch, restore_gc: None
) -> None:
    node = Node(load_scenario(PAPER), pair[1])
    monkeypatch.setenv("HILBENCH_RT", "off")
    assert runtime.tune_realtime(node, "plant") == {"tuning": "off"}
    assert node.spin_s == 0.0 and gc.isenabled()
    monkeypatch.setenv("HILBENCH_RT", "auto")
    monkeypatch.setenv("HILBENCH_RT_SPIN_US", "fast")
    monkeypatch.setattr(os, "sched_setscheduler", lambda *a: None)
    with pytest.raises(ConfigError, match="HILBENCH_RT_SPIN_US"):
        runtime.tune_realtime(node, "plant")


def test_missed_counts_every_miss_and_keeps_the_first(
    pair: tuple[can.BusABC, can.BusABC],
) -> None:
    node = Node(load_scenario(PAPER), pair[1])
    for k in range(MISS_LOG + 5):
        node.missed(
            0.02 * k,
            deadline=100.0 + 0.02 * k,
            seen=100.003 + 0.02 * k,
            budget_s=0.02,
            work_cpu_s=0.001,
            step="controller step",
        )
    assert node.stats.deadline_misses == MISS_LOG + 5
    assert len(node.misses) == MISS_LOG and node.misses[1] == (0.02, 3.0)
    assert len(node.miss_records) == MISS_LOG + 5
    rec = node.miss_records[1]
    assert rec.node == "vcu" and rec.step == "controller step"
    assert rec.late_s == pytest.approx(0.003) and rec.budget_s == 0.02


def test_pin_lockstep_shares_one_cpu_and_leaves_the_recorder(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    pinned: list[set[int]] = []
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {3, 1, 2})
    monkeypatch.setattr(os, "sched_setaffinity", lambda pid, cpus: pinned.append(set(cpus)))
    monkeypatch.delenv(affinity.LOCKSTEP_CPU_ENV, raising=False)
    assert [affinity.pin_lockstep(r) for r in ("plant", "vcu", "gateway")] == [1, 1, 1]
    assert pinned == [{1}, {1}, {1}]
    assert affinity.pin_lockstep("recorder") is None and len(pinned) == 3
    monkeypatch.setenv(affinity.LOCKSTEP_CPU_ENV, "2")
    assert affinity.pin_lockstep("vcu") == 2 and pinned[-1] == {2}
    monkeypatch.setenv(affinity.LOCKSTEP_CPU_ENV, "off")
    assert affinity.pin_lockstep("vcu") is None and len(pinned) == 4
    monkeypatch.setenv(affinity.LOCKSTEP_CPU_ENV, "fast")
    with pytest.raises(ConfigError, match="HILBENCH_LOCKSTEP_CPU='fast'"):
        affinity.pin_lockstep("vcu")


def test_lockstep_cpu_must_be_one_this_process_may_use(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1})
    monkeypatch.setenv(affinity.LOCKSTEP_CPU_ENV, "7")
    with pytest.raises(ConfigError, match=r"allowed: \[0, 1\]"):
        affinity.lockstep_cpu()
    monkeypatch.setenv(affinity.LOCKSTEP_CPU_ENV, "auto")
    assert affinity.lockstep_cpu() == 0
    pinned: list[set[int]] = []
    monkeypatch.setattr(os, "sched_setaffinity", lambda pid, cpus: pinned.append(set(cpus)))
    affinity.pin_this_thread(None)
    affinity.pin_this_thread(1)
    assert pinned == [{1}]


class _Failing(Node):
    def run_lockstep(self) -> None:
        self.stats.sent += 2
        raise NodeError("VCU: broken on purpose")


def test_run_node_writes_the_stats_however_the_run_ends(
    pair: tuple[can.BusABC, can.BusABC], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv("HILBENCH_PROFILE", raising=False)
    node = _Failing(load_scenario(PAPER), pair[1])
    with pytest.raises(NodeError, match="on purpose"):
        runtime.run_node(node, "vcu", tmp_path, cpu=3)
    stats = json.loads((tmp_path / "node-vcu.json").read_text())
    assert stats == {**node.report_stats(), "lockstep_cpu": 3}
    assert stats["sent"] == 2 and "realtime" not in stats  # lockstep: never tuned


def test_run_node_profiles_a_thread_too(
    pair: tuple[can.BusABC, can.BusABC], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("HILBENCH_PROFILE", "prof")
    node = _Failing(load_scenario(PAPER), pair[1])
    with pytest.raises(NodeError):
        runtime.run_node(node, "vcu", tmp_path, host="thread")
    assert (tmp_path / "prof" / "node-vcu.prof").stat().st_size > 0
    assert not (tmp_path / "node-vcu.json").exists()  # the launcher collects thread stats


def test_the_node_command_uses_no_private_helper() -> None:
    tree = ast.parse((ROOT / "hilbench" / "cli" / "node.py").read_text(encoding="utf-8"))
    names = [a.name for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) for a in n.names]
    assert "run_node" in names and not [n for n in names if n.startswith("_")]


def test_realtime_heartbeats_run_in_bench_time_and_the_launcher_check_in_wall_time(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """At dilation 4 a heartbeat goes out every 0.5 s of bench time (2 s of wall time), so a
    dilated run's (timed) bus carries the undilated run's heartbeats; the launcher is looked
    at every 0.5 s of wall time."""
    scn = load_scenario(PAPER, overrides={"clock": {"mode": "realtime", "dilation": 4}})
    bus = open_bus("virtual", "hilbench-test-beat")
    node = Node(scn, bus)
    wall = [1000.0]
    monkeypatch.setattr("hilbench.nodes.base.time.time", lambda: wall[0])
    checks: list[float] = []
    monkeypatch.setattr(node, "check_launcher", lambda what: checks.append(wall[0]))
    try:
        node.start_beats(1000.0, 4.0)
        beats = []
        for _ in range(100):  # 10 s of wall time in 0.1 s steps
            wall[0] += 0.1
            if node.beat():
                beats.append(round(wall[0] - 1000.0, 1))
    finally:
        bus.shutdown()
    assert beats == [2.0, 4.0, 6.0, 8.0, 10.0]  # 2 s of wall time apart
    assert node.stats.by_name.get("HB_VCU") == 5
    assert 18 <= len(checks) <= 20  # every ~0.5 s of wall time
