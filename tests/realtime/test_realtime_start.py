"""A realtime start costs nothing: every shipped scenario (the real roads included), a few
seconds of it on udp-netns (dilation 4) (and the paper's on real vcan0 in the VM tier),
starts with no safe reaction, no rejected frame, no held state and no bench overrun in
metrics.json.

The plant, the gateway and the VCU warm up before READY (hilbench.core.build.warm_up_*):
without that, the plant's first period on udp-netns came 225 ms late (the compiled plant
kernel loading from numba's cache), which cost scenarios/motorway-exit.yaml a bench overrun,
28 deadline misses, a safe reaction, 54 counter rejects and 83 state holds.  Dilation 4 leaves
a loaded test host some room (the VM tier runs beside this one in CI; at 2 one scenario of
ten overran there once); the late first period exceeded even that tenfold.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path
from typing import Any

import pytest

from hilbench.nodes import run_bench
from hilbench.scenario import load_scenario
from tests.helpers import PAPER, SCENARIOS, needs_netns

#: every scenario the product ships: the top level and the real roads
SHIPPED = sorted(SCENARIOS.glob("*.yaml")) + sorted((SCENARIOS / "roads").glob("*.yaml"))


def start_costs(m: dict[str, Any]) -> dict[str, object]:
    """Everything a clean start must leave at zero (empty: clean)."""
    f, rt = m["faults"], m["realtime"]
    bad: dict[str, object] = {
        "safe_reactions": f["safe_reactions"],
        "rejected_crc": f["rejected_crc"],
        "rejected_counter": f["rejected_counter"],
        "state_holds": f["state_holds"],
        "bench_overruns": rt["bench_overruns"],
    }
    out = {k: v for k, v in bad.items() if v}
    if not m["complete"]:
        out["failure"] = m["failure"]
    return out


def realtime_run(
    tmp: Path, scenario: Path, interface: str, channel: str = "vcan0"
) -> dict[str, Any]:
    over = {"clock.mode": "realtime", "clock.dilation": 4.0, "duration_s": 2.0}
    scn = load_scenario(scenario, overrides=over)
    res = run_bench(
        scn, out_dir=tmp / "run", base_dir=scenario.parent, interface=interface, channel=channel
    )
    return res.metrics


def test_every_shipped_scenario_is_covered() -> None:
    assert len(SHIPPED) >= 14 and PAPER in SHIPPED
    # every YAML under scenarios/ but the sweep specs (scenarios/sweeps: not scenarios)
    shipped = {p for p in SCENARIOS.rglob("*.yaml") if "sweeps" not in p.parts}
    assert set(SHIPPED) == shipped


@pytest.mark.slow
@needs_netns
@pytest.mark.parametrize("scenario", SHIPPED, ids=lambda p: p.stem)
def test_realtime_start_is_clean_on_udp_netns(tmp_path: Path, scenario: Path) -> None:
    if "commonroad" in scenario.stem and importlib.util.find_spec("vehiclemodels") is None:
        pytest.skip("the commonroad extra (vehiclemodels) is not installed")
    m = realtime_run(tmp_path, scenario, "udp-netns")
    assert start_costs(m) == {}, m["realtime"]["verdict"]
    assert m["samples"] >= 90
