"""The lockstep bench on a bus with timing of its own (docs/network.md, "The lockstep bench on
the timed bus"): the plant node runs the medium, and the run equals ``hilbench sim`` with the
same bus; ``hilbench busload`` of the run's network.log measures the load it reports."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from hilbench.cli.app import app
from hilbench.nodes import BenchResult, run_bench
from hilbench.scenario import Scenario, load_scenario
from hilbench.sim.runner import SimResult, simulate
from tests.helpers import PAPER, interfaces

from .test_bench_vs_sim import QUANT_BOUND_M

#: 60 % synthetic restbus beside the bench's own frames (~75 % in all) and bit errors: the
#: command's latency, the gateway's draw and the reports' delivery all come from the medium.
TIMED: dict[str, Any] = {
    "bus": {"timing": {"bit_error_rate": 1e-4}, "restbus": [{"kind": "load", "load": 0.6}]}
}

_sim: dict[int, SimResult] = {}
_bench: dict[tuple[str, int, str], BenchResult] = {}


def _scn(seed: int) -> Scenario:
    return load_scenario(PAPER, overrides={**TIMED, "seed": seed})


def _sim_run(base: Path, seed: int) -> SimResult:
    if seed not in _sim:
        _sim[seed] = simulate(
            _scn(seed),
            base_dir=PAPER.parent,
            out_dir=base / f"timed-sim-{seed}",
            bus_quantisation=True,
            include_timing=False,
        )
    return _sim[seed]


def _bench_run(base: Path, interface: str, seed: int, tag: str = "a") -> BenchResult:
    key = (interface, seed, tag)
    if key not in _bench:
        _bench[key] = run_bench(
            _scn(seed),
            out_dir=base / f"timed-{interface}-{seed}-{tag}",
            base_dir=PAPER.parent,
            interface=interface,
            include_timing=False,
            ready_timeout_s=600.0,
        )
    return _bench[key]


def _column(path: Path, name: str) -> list[str]:
    with path.open() as fh:
        return [row[name] for row in csv.DictReader(fh)]


def _us(values: list[str]) -> list[int | None]:
    return [None if v == "" else round(float(v) * 1e6) for v in values]


@pytest.mark.slow
@pytest.mark.parametrize("interface", interfaces(socketcan=True))
def test_timed_lockstep_bench_equals_the_simulation(bench_dir: Path, interface: str) -> None:
    b = _bench_run(bench_dir, interface, 1)
    s = _sim_run(bench_dir, 1)
    assert s.out_dir is not None
    bt, st = b.out_dir / "trace.csv", s.out_dir / "trace.csv"
    # the same draws, commands and latches, to the printed digit
    for col in ("drawn_delay", "cmd", "cmd_seq", "applied_seq", "overwritten"):
        assert _column(bt, col) == _column(st, col), col
    # the arrivals the SBW saw: the medium's delivery times (the bench's frames carry whole
    # microseconds, the simulation the exact time: one us apart at most)
    ab, as_ = _us(_column(bt, "applied_arrived")), _us(_column(st, "applied_arrived"))
    assert [x is None for x in ab] == [x is None for x in as_]
    pairs = [(x, y) for x, y in zip(ab, as_, strict=True) if x is not None and y is not None]
    assert pairs and max(abs(x - y) for x, y in pairs) <= 1
    bm, sm = b.metrics, s.metrics
    # the same bus: every count, load window and latency of the medium
    assert bm["network"] == sm["network"]
    net: dict[str, Any] = bm["network"]  # type: ignore[assignment]
    assert net["restbus_frames"] > 10_000 and net["error_frames"] > 50
    assert 0.7 < net["load"]["mean"] < 0.8
    samples = int(bm["samples"])  # type: ignore[call-overload]
    assert samples == sm["samples"] and samples > 300
    for key in ("tracking_error_m", "yaw_rate_error_rad_s", "sideslip_error_rad"):
        vb = bm[key]["mean"]  # type: ignore[index]
        vs = sm[key]["mean"]  # type: ignore[index]
        assert abs(vb - vs) <= 0.01 * abs(vs), key
    te_b = bm["tracking_error_m"]["mean"]  # type: ignore[index]
    te_s = sm["tracking_error_m"]["mean"]  # type: ignore[index]
    assert abs(te_b - te_s) <= QUANT_BOUND_M
    # the medium's latency, not the drawn delay alone, reached the SBW: arrival - send >
    # drawn delay for every applied command
    sent = dict(zip(_column(bt, "cmd_seq"), _column(bt, "drawn_delay"), strict=True))
    applied = _column(bt, "applied_seq")
    arrived = _column(bt, "applied_arrived")
    checked = 0
    for seq, t in zip(applied, arrived, strict=True):
        if seq and t and sent.get(seq):
            assert float(t) - 0.02 * int(seq) > float(sent[seq]), seq
            checked += 1
    assert checked > 300


@pytest.mark.slow
def test_busload_of_the_network_log_equals_the_runs_load(bench_dir: Path, tmp_path: Path) -> None:
    b = _bench_run(bench_dir, "virtual", 1)
    net: dict[str, Any] = b.metrics["network"]  # type: ignore[assignment]
    log = b.out_dir / "network.log"
    res = CliRunner().invoke(
        app, ["busload", str(log), "--bitrate", "500000", "--data-bitrate", "2000000", "--json"]
    )
    assert res.exit_code == 0, res.output
    j = json.loads(res.output)
    assert j["frames"] == net["frames"]  # every frame the medium delivered, restbus included
    assert j["load_mean"] == pytest.approx(net["load"]["mean"], rel=0.02)
    # bus.log stays the host bus's record: the bench protocol's frames, no restbus
    host = (b.out_dir / "bus.log").read_text().splitlines()
    assert 0 < len(host) < net["frames"] - net["restbus_frames"] + 4 * int(b.metrics["samples"])  # type: ignore[call-overload]


@pytest.mark.slow
def test_two_timed_lockstep_runs_give_the_same_bytes(bench_dir: Path) -> None:
    a = _bench_run(bench_dir, "virtual", 2, "a")
    b = _bench_run(bench_dir, "virtual", 2, "b")
    for name in ("bus.log", "network.log", "trace.csv", "metrics.json"):
        assert (a.out_dir / name).read_bytes() == (b.out_dir / name).read_bytes(), name
    c = _bench_run(bench_dir, "virtual", 3)  # another seed: another bus
    assert (c.out_dir / "network.log").read_bytes() != (a.out_dir / "network.log").read_bytes()


@pytest.mark.slow
def test_replay_of_a_timed_run_decodes_its_host_bus(bench_dir: Path, tmp_path: Path) -> None:
    b = _bench_run(bench_dir, "virtual", 1)
    out = tmp_path / "replay"
    res = CliRunner().invoke(app, ["replay", str(b.out_dir / "bus.log"), "-o", str(out), "-q"])
    assert res.exit_code == 0, res.output
    assert (out / "trace.csv").read_bytes() == (b.out_dir / "trace.csv").read_bytes()
    run = json.loads((b.out_dir / "metrics.json").read_text())
    rep = json.loads((out / "metrics.json").read_text())
    assert "network" in run and "network" not in rep  # the medium is not in a candump log
    for key in ("tracking_error_m", "yaw_rate_error_rad_s", "samples", "tau_recovery"):
        assert rep[key] == run[key], key


#: Every gateway fault the lockstep timed bus carries (outage windows are refused beside it:
#: tests/network/test_network_checks.py), each often enough to meet the others.
FAULTS: dict[str, Any] = {
    "loss": {"p": 0.05},
    "gilbert_elliott": {"p_good_to_bad": 0.03, "p_bad_to_good": 0.4},
    "duplicate": {"p": 0.1},
    "reorder": {"p": 0.1, "extra_delay_s": 0.03},
    "corrupt": {"p": 0.1, "bits": 2},
}


@pytest.mark.slow
@pytest.mark.parametrize("interface", interfaces())
def test_timed_lockstep_bench_with_faults_equals_the_simulation(
    bench_dir: Path, interface: str
) -> None:
    """The plant's medium carries the gateway's faults as the simulation's gateway injects
    them: the same drops, duplicates, corrupted copies and reorder extras (its copy of the
    fault stream, planned at the medium's arrival), so commands, latches, rejections and
    the bus equal the simulation's."""
    scn = load_scenario(PAPER, overrides={**TIMED, "seed": 4, "faults": FAULTS})
    b = run_bench(
        scn,
        out_dir=bench_dir / f"timed-faults-{interface}",
        base_dir=PAPER.parent,
        interface=interface,
        include_timing=False,
        ready_timeout_s=600.0,
    )
    s = simulate(
        scn,
        base_dir=PAPER.parent,
        out_dir=bench_dir / f"timed-faults-sim-{interface}",
        bus_quantisation=True,
        include_timing=False,
    )
    assert s.out_dir is not None
    bt, st = b.out_dir / "trace.csv", s.out_dir / "trace.csv"
    for col in ("drawn_delay", "cmd", "cmd_seq", "applied_seq", "overwritten"):
        assert _column(bt, col) == _column(st, col), col
    bm, sm = b.metrics, s.metrics
    assert bm["network"] == sm["network"]
    fb, fs = bm["faults"], sm["faults"]
    assert isinstance(fb, dict) and isinstance(fs, dict)
    for key in ("injected", "rejected_crc", "rejected_counter", "safe_reactions"):
        assert fb[key] == fs[key], key
    injected = fb["injected"]
    for kind in ("loss", "gilbert_elliott", "duplicate", "corrupt", "reorder"):
        assert injected[kind] > 3, (kind, injected)
    assert fb["rejected_crc"] > 3
    for key in ("tracking_error_m", "yaw_rate_error_rad_s"):
        vb = bm[key]["mean"]  # type: ignore[index]
        vs = sm[key]["mean"]  # type: ignore[index]
        assert abs(vb - vs) <= 0.01 * abs(vs), key
