"""The realtime bench on a bus with timing of its own (docs/network.md, "The realtime bench on
the timed bus"): the nodes' frames pass the relay, which holds each for its queueing,
arbitration and wire time and puts it, with the restbus, on the host bus at its delivery time.
So bus.log is the medium's record: ``hilbench busload`` of it measures the load the run
reports, and every command reaches the SBW no sooner than its frames' wire time allows."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from hilbench.bus.codec import Codec
from hilbench.cli.app import app
from hilbench.network.framelen import wire_time
from hilbench.network.types import WireFrame
from hilbench.nodes import BenchResult, run_bench
from hilbench.scenario import load_scenario
from tests.helpers import PAPER, interfaces

#: A slow bus (250 kbit/s, no bit-rate switch: the bench's own frames are ~45 % of it, the
#: 12-byte command ~0.6 ms on the wire), a 30 % restbus and bit errors, no injected delay:
#: whatever delay the commands meet is the bus's.  The bit error rate is low enough that the
#: bus time of error frames and destroyed attempts, which no candump log has, stays well
#: inside the 2 % (at 1e-4 it is 1-2 % of the load by itself: measured -0.8 to -2.0 %).
BITRATE = 250_000
TIMED: dict[str, Any] = {
    "clock": {"mode": "realtime"},
    "duration_s": 3.0,
    "delay": {"kind": "none"},
    "bus": {
        "timing": {"bitrate": BITRATE, "data_bitrate": BITRATE, "bit_error_rate": 2e-5},
        "restbus": [{"kind": "load", "load": 0.3}],
    },
}

#: The same run on the bench's untimed bus: the delay the bench's own handling adds (the
#: controller's computation after the sample, the nodes' receive and send).
UNTIMED: dict[str, Any] = {k: v for k, v in TIMED.items() if k != "bus"}

_runs: dict[tuple[str, bool], BenchResult] = {}


#: Dilation per host bus: 1 here; 40 in the VM tier, which stretches bench time, bus time
#: included.  Python is ~12x slower there, and the tier runs beside the host tier: at 10 the
#: relay kept the bus with the VM alone but not beside two busy loops (its wake-ups and the
#: vCPU stalls of ~100 ms came to seconds of lateness; docs/network.md); ``auto`` would choose
#: ~150 from the first controller step's warm-up, a 7-minute run.  The VM's runs are half as
#: long (still > 50 commands and > 500 restbus frames).
DILATION = {"socketcan": 40.0}
DURATION = {"socketcan": 1.5}


def _run(base: Path, interface: str, timed: bool = True) -> BenchResult:
    key = (interface, timed)
    if key not in _runs:
        clock = {"mode": "realtime", "dilation": DILATION.get(interface, 1.0)}
        overrides = {
            **(TIMED if timed else UNTIMED),
            "clock": clock,
            "duration_s": DURATION.get(interface, TIMED["duration_s"]),
        }
        _runs[key] = run_bench(
            load_scenario(PAPER, overrides=overrides),
            out_dir=base / f"rt-{'timed' if timed else 'untimed'}-{interface}",
            base_dir=PAPER.parent,
            interface=interface,
            include_timing=True,
            ready_timeout_s=600.0,
        )
    return _runs[key]


def _delays(res: BenchResult) -> list[float]:
    """Each applied command's arrival at the SBW minus its send stamp (s), sorted."""
    with (res.out_dir / "trace.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    return sorted(
        float(r["applied_arrived"]) - float(r["applied_sent"])
        for r in rows
        if r["applied_arrived"] and r["applied_sent"]
    )


def _log_ids(path: Path) -> list[int]:
    out = []
    for line in path.read_text().splitlines():
        ident = line.split()[2].split("#")[0]
        out.append(int(ident, 16))
    return out


@pytest.mark.slow
@pytest.mark.parametrize("interface", interfaces(socketcan=True))
def test_bus_log_is_the_medium_record_and_busload_measures_its_load(
    bench_dir: Path, interface: str
) -> None:
    res = _run(bench_dir, interface)
    m = res.metrics
    assert m["complete"] is True
    net = m["network"]
    assert isinstance(net, dict)
    relay = net["relay"]
    assert relay["error"] is None
    # the host kept the bus: 99 % of the frames went out within a quarter of a period of
    # their delivery times (else the checks below would measure the host, not the bus)
    assert relay["kept"] is True, (relay["late_ms"], relay["intake_ms"], relay["kept_bound_ms"])
    # every frame the medium carried went onto the host bus, once
    assert relay["frames_out"] == net["frames"]
    assert relay["frames_in"] + net["restbus_frames"] == net["frames"]
    ids = _log_ids(res.out_dir / "bus.log")
    db = Codec().database
    clock_ids = {m.frame_id for m in db.messages if m.name.startswith("CLK_")}
    bench_ids = {m.frame_id for m in db.messages}
    clock_lines = sum(1 for i in ids if i in clock_ids)
    assert 2 <= clock_lines <= 8  # START, STOP and their acknowledgements: not on the medium
    assert len(ids) == net["frames"] + clock_lines
    assert sum(1 for i in ids if i not in bench_ids) == net["restbus_frames"] > 500
    assert net["error_frames"] > 0
    # hilbench busload of bus.log: the run's own load within 2 %
    out = CliRunner().invoke(
        app,
        [
            "busload",
            str(res.out_dir / "bus.log"),
            "--bitrate",
            str(BITRATE),
            "--data-bitrate",
            str(BITRATE),
            "--dilation",
            str(m["realtime"]["dilation"]),  # type: ignore[index]
            "--json",
        ],
    )
    assert out.exit_code == 0, out.output
    measured = json.loads(out.output)["load_mean"]
    reported = net["load"]["mean"]
    assert 0.5 < reported < 0.95
    assert abs(measured - reported) <= 0.02 * reported, (measured, reported)


@pytest.mark.slow
@pytest.mark.parametrize("interface", interfaces(socketcan=True))
def test_every_command_meets_the_bus_delay(bench_dir: Path, interface: str) -> None:
    res = _run(bench_dir, interface)
    base = _run(bench_dir, interface, timed=False)
    delays, untimed = _delays(res), _delays(base)
    assert len(delays) > 50 and len(untimed) > 50
    db = Codec().database
    cmd = db.get_message_by_name("VCU_TargetAngle")
    frame = WireFrame(0.0, "VCU", int(cmd.frame_id), bytes(int(cmd.length)), is_fd=cmd.is_fd)
    two_frames = 2 * wire_time(frame, BITRATE, BITRATE)  # the command and its forward
    assert two_frames > 1e-3
    # no command arrives sooner than its two frames' wire time (less the nodes' clock
    # offsets, each node's time starting at the START it saw: well under 0.5 ms)
    assert delays[0] >= two_frames - 5e-4, (delays[0], two_frames)
    lat = res.metrics["network"]["latency_ms"]  # type: ignore[index]
    p50_net = (lat["VCU_TargetAngle"]["p50"] + lat["SBW_TargetAngle"]["p50"]) / 1e3
    added = delays[len(delays) // 2] - untimed[len(untimed) // 2]
    # the relay's own lateness on this host, as it reports it (p99 of every frame, restbus
    # included: a bound on what the host added to the median command; bench s)
    relay = res.metrics["network"]["relay"]  # type: ignore[index]
    host = relay["late_ms"]["p99"] / 1e3 / float(res.metrics["realtime"]["dilation"])  # type: ignore[index]
    # the bus adds its latency, and the host what the relay says it added, to what the
    # bench's own handling takes (p50 against p50; the untimed bench's sends also carry the
    # in-process recorder's writes, the timed ones not)
    assert 0.4 * p50_net <= added <= p50_net + host + 3e-3, (added, p50_net, host)
    assert res.metrics["delay_s"]["max"] == 0.0  # type: ignore[index]


@pytest.mark.slow
def test_the_run_says_the_bus_load_and_the_relays_lateness_in_one_line(bench_dir: Path) -> None:
    from hilbench.cli.run import relay_line

    net = _run(bench_dir, "virtual").metrics["network"]
    assert isinstance(net, dict)
    line = relay_line(net)
    assert line.startswith(f"timed bus: load {net['load']['mean']:.1%} mean, {net['frames']} ")
    assert f"p99 {net['relay']['late_ms']['p99']:.2f} ms" in line
    assert "NOT KEPT" not in line
    late = {**net, "relay": {**net["relay"], "kept": False, "kept_bound_ms": 5.0}}
    assert "NOT KEPT: p99 above 5.0 ms" in relay_line(late)
    assert "raise clock.dilation" in relay_line(late)
