"""Realtime runs carry the stall probe and attribute every deadline miss in metrics.json."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
import yaml

from hilbench.bus.netns import netns_available
from hilbench.nodes import run_bench
from hilbench.realtime.probe import StallProbe, read_probe_file
from hilbench.scenario import load_scenario
from tests.helpers import PAPER


def _realtime(tmp_path: Path, interface: str, **over: object) -> dict[str, Any]:
    scn = load_scenario(PAPER, overrides={"clock.mode": "realtime", "duration_s": 1.0, **over})
    res = run_bench(
        scn, out_dir=tmp_path, base_dir=PAPER.parent, interface=interface, ready_timeout_s=120
    )
    return res.metrics


def _check_section(m: dict[str, Any]) -> dict[str, Any]:
    rt: dict[str, Any] = m["realtime"]
    assert m["complete"] is True
    assert rt["misses"] == m["deadline_misses"]
    assert rt["misses"] == rt["host_stalls"] + rt["bench_overruns"] + rt["other"] + rt["unrecorded"]
    assert rt["probe"]["ok"] is True, rt["probe"]
    assert rt["probe"]["cpus"], "the probe watched no CPU"
    assert isinstance(rt["verdict"], str)
    if rt["misses"] == 0:
        assert rt["verdict"] == "clean"
    return rt


@pytest.mark.slow
def test_a_realtime_run_on_virtual_attributes_its_misses(tmp_path: Path) -> None:
    m = _realtime(tmp_path, "virtual", **{"clock.dilation": 2.0})
    rt = _check_section(m)
    assert rt["dilation"] == 2.0
    assert "miss_records" not in json.dumps(m["bus"]["nodes"])  # kept in node files only
    assert sorted(p.name for p in tmp_path.glob("probe-cpu*.txt"))


@pytest.mark.slow
@pytest.mark.netns
def test_a_realtime_run_on_udp_netns_attributes_its_misses(tmp_path: Path) -> None:
    ok, why = netns_available()
    if not ok:
        pytest.skip(f"udp-netns unavailable: {why}")
    m = _realtime(tmp_path, "udp-netns", **{"clock.dilation": 2.0})
    _check_section(m)
    node_files = {p.name for p in tmp_path.glob("node-*.json")}
    assert {"node-vcu.json", "node-plant.json"} <= node_files


@pytest.mark.slow
def test_the_probe_can_be_switched_off(tmp_path: Path) -> None:
    m = _realtime(tmp_path, "virtual", **{"clock.dilation": 2.0, "clock.probe": False})
    rt = m["realtime"]
    assert rt["probe"] == {"ok": False, "problem": "off"}
    if rt["misses"]:
        assert rt["verdict"].startswith(("unattributed", "bench overruns"))
    assert not list(tmp_path.glob("probe-cpu*.txt"))


@pytest.mark.slow
def test_auto_dilation_is_chosen_written_down_and_used(tmp_path: Path) -> None:
    m = _realtime(tmp_path, "virtual", **{"clock.dilation": "auto"})
    rt = _check_section(m)
    chosen = rt["calibration"]["chosen"]
    assert chosen >= 1 and rt["dilation"] == chosen
    resolved = yaml.safe_load((tmp_path / "scenario.yaml").read_text(encoding="utf-8"))
    assert resolved["clock"]["dilation"] == chosen
    assert rt["bench_overruns"] == 0, rt


def test_the_probe_reports_a_forced_stall(tmp_path: Path) -> None:
    """SIGSTOP of a probe process is a stall it cannot see itself; its trailer shows the late
    wake-up instead (a gap as long as the stop)."""
    import os
    import signal
    import time

    probe = StallProbe(tmp_path, period_s=0.001, threshold_s=0.0005)
    with probe.running():
        time.sleep(0.3)
        pids = [int(p.name) for p in Path("/proc").iterdir() if p.name.isdigit()]
        mine = []
        for pid in pids:
            try:
                cmd = (Path("/proc") / str(pid) / "cmdline").read_bytes()
            except OSError:
                continue
            if b"hilbench.realtime.probe" in cmd and str(tmp_path).encode() in cmd:
                mine.append(pid)
        assert mine
        os.kill(mine[0], signal.SIGSTOP)
        time.sleep(0.1)
        os.kill(mine[0], signal.SIGCONT)
        time.sleep(0.1)
    assert probe.report.ok, probe.report.problem
    longest = max((g.end - g.start for g in probe.report.gaps), default=0.0)
    assert longest >= 0.08
    info, _gaps = read_probe_file(next(tmp_path.glob("probe-cpu*.txt")))
    assert "end" in info and "wakeups" in info
