"""The external VCU on real vcan0 (socketcan): examples/external_vcu.py as its own process
next to the bench's node processes.  Lockstep: the numbers equal the in-process plugin run of
the same controller; realtime: the run completes and metrics.json counts the missed periods."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from tests.nodes.extvcu import (
    example_args,
    external_run,
    plugin_run,
    process_sidecar,
    same_numbers,
    scenario,
)

DURATION_S = 4.0  # the motorway exit's straight lead-in (200 periods; minutes in the VM)
# the example imports python-can, cantools and numpy and parses the DBC before its first
# heartbeat: minutes in the software-emulated VM, so the bench waits longer than its 60 s default
EXTERNAL: dict[str, object] = {
    "bus.external": ["vcu"],
    "bus.external_start_s": 900.0,
    "controller.kind": "stanley",
}


@pytest.mark.timeout(1800)
def test_vcan0_lockstep_external_vcu_equals_in_process_plugin(tmp_path: Path) -> None:
    ref = plugin_run(tmp_path / "plugin", duration_s=DURATION_S)
    got: dict[str, Any] = {}
    side = process_sidecar(lambda ctx: example_args("socketcan", "vcan0", "--timeout", "600"), got)
    scn = scenario(duration_s=DURATION_S, extra=EXTERNAL)
    res = external_run(tmp_path / "ext", "socketcan", "vcan0", side, scn)
    assert got["code"] == 0, got["stderr"]
    a: dict[str, Any] = ref.metrics
    b: dict[str, Any] = res.metrics
    assert b["complete"] is True and b["bus"]["interface"] == "socketcan"
    assert a["samples"] == b["samples"] == got["counts"]["commands"] == 200
    assert same_numbers(a, b) == []
    assert a["tracking_error_m"]["rms"] == b["tracking_error_m"]["rms"]  # (and every number)
    assert b["external_vcu"]["missed"] == 0


@pytest.mark.timeout(1200)
def test_vcan0_realtime_external_vcu_completes_with_misses_reported(tmp_path: Path) -> None:
    got: dict[str, Any] = {}
    # realtime at dilation 40 (one bench second per 40 wall seconds, as clock.dilation: auto
    # chooses in this VM, tests/vcan/test_vcan_realtime.py): at dilation 1 the emulated guest
    # runs the example's python-can + cantools loop ~12x too slowly to answer most periods
    args = example_args(
        "socketcan", "vcan0", "--mode", "realtime", "--drop-every", "10", "--dilation", "40"
    )
    args += ["--timeout", "600"]
    side = process_sidecar(lambda ctx: args, got)
    # 1.5 s (75 periods, 60 s of wall time at dilation 40): every tenth answer dropped
    scn = scenario("realtime", 1.5, extra={**EXTERNAL, "clock.dilation": 40.0})
    res = external_run(tmp_path / "rt", "socketcan", "vcan0", side, scn)
    assert got["code"] == 0, got["stderr"]
    m: dict[str, Any] = res.metrics
    assert m["complete"] is True
    ext = m["external_vcu"]
    assert ext["mode"] == "realtime" and ext["samples"] >= 70
    # the example dropped every tenth answer and the bench counted misses.  Not one miss per
    # drop: one command answers every sample still open within Ts x dilation of its own log
    # stamp (hilbench/nodes/external.py), so when the plant's frame of sample k left late (a
    # vCPU stall of the loaded host) and the next came on time, the answer to k + 1 answers k
    # too (CI of d383dd5: 4 misses counted, 5 wanted)
    assert got["counts"]["dropped"] >= ext["samples"] // 10 - 2
    assert ext["missed"] >= 1
    assert ext["answered"] + ext["missed"] == ext["samples"]
    assert ext["answered"] >= ext["samples"] // 2
