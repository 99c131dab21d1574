"""An external VCU (examples/external_vcu.py: python-can and cantools only) against the bench.

Lockstep: its run equals the in-process plugin run of the same controller number for number
(and bus.log line for line, but for the VCU's heartbeats), on python-can's ``virtual`` bus
(the example in a thread, bridged to the bench's channel) and on ``udp-netns`` (the example
as its own process inside the bench's private network namespace).  Realtime: the run
completes and metrics.json counts the periods it missed.  A VCU that dies mid-run, or never
comes, ends the run with one line naming what is missing, and the log and metrics stay.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import pytest

from hilbench.bus.factory import udp_group_for
from hilbench.bus.netns import netns_available
from hilbench.errors import NodeError
from hilbench.nodes import BenchResult

from .extvcu import (
    example_args,
    external_run,
    log_without_vcu_heartbeats,
    plugin_run,
    process_sidecar,
    same_numbers,
    scenario,
    thread_sidecar,
)

NETNS, WHY_NOT = netns_available()


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> BenchResult:
    return plugin_run(tmp_path_factory.mktemp("plugin") / "run")


def test_lockstep_virtual_equals_in_process_plugin(reference: BenchResult, tmp_path: Path) -> None:
    got: dict[str, Any] = {}
    res = external_run(
        tmp_path / "ext",
        "virtual",
        "ext-vcu-test",
        thread_sidecar(example_args("virtual", "ext-vcu-test"), got),
    )
    assert got["code"] == 0
    a: dict[str, Any] = reference.metrics
    b: dict[str, Any] = res.metrics
    assert b["complete"] is True
    n = a["samples"]
    assert n == b["samples"] and isinstance(n, int) and n > 1000  # the whole motorway exit
    assert same_numbers(a, b) == []
    rms = a["tracking_error_m"]["rms"]
    assert rms == b["tracking_error_m"]["rms"] and rms > 0
    ext = b["external_vcu"]
    assert ext["samples"] == ext["answered"] == ext["commands"] == n
    assert ext["missed"] == 0
    assert log_without_vcu_heartbeats(reference.out_dir / "bus.log") == log_without_vcu_heartbeats(
        res.out_dir / "bus.log"
    )
    bridge = b["bus"]["bridge"]
    assert bridge["send_errors"] == 0 and bridge["from_outer"] >= 2 * n  # command + ack


@pytest.mark.skipif(not NETNS, reason=f"udp-netns: {WHY_NOT}")
def test_lockstep_udp_netns_process_equals_in_process_plugin(
    reference: BenchResult, tmp_path: Path
) -> None:
    got: dict[str, Any] = {}
    side = process_sidecar(
        lambda ctx: example_args("udp_multicast", udp_group_for(ctx.channel)), got
    )
    res = external_run(tmp_path / "ext", "udp-netns", "vcan0", side)
    assert got["code"] == 0, got["stderr"]
    assert got["counts"]["commands"] == reference.metrics["samples"]
    m: dict[str, Any] = res.metrics
    assert same_numbers(reference.metrics, m) == []
    assert m["external_vcu"]["missed"] == 0
    assert "vcu" not in m["bus"]["nodes"]


def test_realtime_external_vcu_completes_with_misses_reported(tmp_path: Path) -> None:
    """Realtime, the example skips every 10th command: the run completes and metrics.json
    counts those periods (and any the host made late) as missed."""
    got: dict[str, Any] = {}
    args = example_args("virtual", "ext-vcu-rt", "--mode", "realtime", "--drop-every", "10")
    scn = scenario("realtime", 6.0, extra={"bus.external": ["vcu"], "controller.kind": "stanley"})
    res = external_run(tmp_path / "rt", "virtual", "ext-vcu-rt", thread_sidecar(args, got), scn)
    assert got["code"] == 0
    m: dict[str, Any] = res.metrics
    assert m["complete"] is True
    ext = m["external_vcu"]
    assert ext["mode"] == "realtime"
    assert ext["samples"] >= 290
    assert ext["missed"] >= ext["samples"] // 10 - 2  # the dropped ones at least
    assert ext["answered"] + ext["missed"] == ext["samples"]
    assert ext["answered"] >= ext["samples"] // 2
    assert len(ext["first_misses"]) == min(ext["missed"], 20)
    on_disk = json.loads((res.out_dir / "metrics.json").read_text(encoding="utf-8"))
    assert on_disk["external_vcu"]["missed"] == ext["missed"]


def test_lockstep_vcu_that_dies_ends_the_run_with_one_line(tmp_path: Path) -> None:
    got: dict[str, Any] = {}
    args = example_args("virtual", "ext-vcu-dies", "--crash-after", "50")
    scn = scenario(extra={"bus.external": ["vcu"], "bus.external_timeout_s": 1.0})
    t0 = time.monotonic()
    with pytest.raises(NodeError) as err:
        external_run(tmp_path / "dies", "virtual", "ext-vcu-dies", thread_sidecar(args, got), scn)
    assert time.monotonic() - t0 < 30
    assert got["code"] == 3
    msg = str(err.value)
    assert "CLK_Ack_VCU for tick 50 from the external VCU within 1 s" in msg
    assert "docs/can.md" in msg and "\n" not in msg
    m = json.loads((tmp_path / "dies" / "metrics.json").read_text(encoding="utf-8"))
    assert m["complete"] is False and "tick 50" in m["failure"]
    assert m["samples"] >= 50
    assert m["external_vcu"]["answered"] == 50
    assert (tmp_path / "dies" / "bus.log").read_text(encoding="ascii").count(" 0A0##") == 50


def test_no_external_vcu_fails_at_start_with_one_line(tmp_path: Path) -> None:
    scn = scenario(extra={"bus.external": ["vcu"], "bus.external_start_s": 0.5})
    with pytest.raises(NodeError, match=r"no external VCU on the bus: neither HB_VCU nor "):
        external_run(tmp_path / "none", "virtual", "ext-vcu-none", None, scn)
    m = json.loads((tmp_path / "none" / "metrics.json").read_text(encoding="utf-8"))
    assert m["complete"] is False and "bus.external_start_s" in m["failure"]
