"""Realtime on real vcan0 in the VM (~12x slower than the host): ``clock.dilation: auto``
picks a dilation that leaves the bench no overrun, every miss is attributed, per node, and
the start (warm-up before START, issue 30) costs no SBW safe reaction, no counter or CRC
reject and no state hold: the guest-sized dilation is what a fixed dilation 2 lacked there.
(A fixed dilation runs on vcan0 in tests/vcan/test_vcan_fuzz.py and test_vcan_external_vcu.py.)"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import yaml

from hilbench.nodes import run_bench
from hilbench.scenario import load_scenario
from tests.helpers import PAPER


def test_auto_dilation_completes_with_zero_bench_overruns(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # the nodes with the kernels the install has, as a user runs them (whatever
    # HILBENCH_KERNELS the caller's environment holds)
    monkeypatch.delenv("HILBENCH_KERNELS", raising=False)
    said: list[str] = []
    scn = load_scenario(
        PAPER,
        overrides={"clock.mode": "realtime", "clock.dilation": "auto", "duration_s": 1.0},
    )
    res = run_bench(
        scn,
        out_dir=tmp_path,
        base_dir=PAPER.parent,
        interface="socketcan",
        channel="vcan0",
        ready_timeout_s=600.0,
        announce=said.append,
    )
    m = res.metrics
    rt: dict[str, Any] = m["realtime"]  # type: ignore[assignment]
    assert m["complete"] is True
    chosen = rt["calibration"]["chosen"]
    assert any(line.startswith("clock.dilation auto:") for line in said), said
    resolved = yaml.safe_load((tmp_path / "scenario.yaml").read_text(encoding="utf-8"))
    assert resolved["clock"]["dilation"] == chosen == rt["dilation"]
    assert rt["probe"]["ok"] is True, rt["probe"]
    assert rt["bench_overruns"] == 0, rt
    faults: dict[str, Any] = m["faults"]  # type: ignore[assignment]
    start = {k: faults[k] for k in ("safe_reactions", "rejected_counter", "rejected_crc")}
    assert start == {"safe_reactions": 0, "rejected_counter": 0, "rejected_crc": 0}, (
        start,
        rt["verdict"],
    )
    assert faults["state_holds"] in (0, None), (faults, rt["verdict"])
    assert rt["misses"] == m["deadline_misses"]
    misses = m["deadline_misses"]
    assert isinstance(misses, int) and misses >= 0
    assert int(m["samples"]) >= 45  # type: ignore[call-overload]  # 1 s at Ts 0.02
    nodes = m["bus"]["nodes"]  # type: ignore[index]
    assert all("deadline_misses" in v for v in nodes.values())
    print(f"VM: dilation auto chose {chosen}; {rt['verdict']}; {rt['calibration']}")
