"""The SBW's E2E checks, timeout and safe reaction (pure core: what sim and bench share)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from hilbench.bus import E2EVerdict, SafeReaction
from hilbench.core.build import build_sbw, counter_window
from hilbench.core.cores import SbwPlantCore
from hilbench.delay.types import Command
from hilbench.scenario import load_scenario
from hilbench.vehicle import VehiclePlant
from tests.helpers import scenario_file

from .conftest import FaultTable

TS = 0.02


def _core(tmp: Path, extra: str = "") -> SbwPlantCore:
    scn = load_scenario(scenario_file(tmp, extra))
    core, _, _ = build_sbw(scn, base_dir=tmp)
    return core


def _cmd(k: int, value: float = 0.05) -> Command:
    return Command(seq=k, value=value, sent_s=k * TS)


def test_bad_crc_is_rejected_counted_and_flagged(tmp_path: Path, fault_table: FaultTable) -> None:
    core = _core(tmp_path)
    assert core.receive(_cmd(0), 0.0, alive=0) is E2EVerdict.INITIAL
    assert core.receive(_cmd(1, 0.3), 0.005, alive=1, crc_ok=False) is E2EVerdict.BAD_CRC
    ev = core.advance(TS)[0]
    assert ev.crc_fault and not ev.counter_fault
    assert ev.latch.applied == _cmd(0)  # the corrupted command never reached the mailbox
    assert core.rejected_crc == 1
    assert not core.advance(2 * TS)[0].crc_fault  # the flag is per cycle
    fault_table.record("corrupt command", "bad CRC at the SBW (core)", "rejected, flagged, counted")


def test_counter_checks(tmp_path: Path, fault_table: FaultTable) -> None:
    core = _core(tmp_path)  # peak 3 Ts: window ceil(3) + 1 = 4
    assert core.guard.window == 4
    for k in range(3):
        assert core.receive(_cmd(k), k * TS, alive=k).accepted
    assert core.receive(_cmd(2), 2 * TS, alive=2) is E2EVerdict.REPEATED
    assert core.receive(_cmd(10), 3 * TS, alive=10) is E2EVerdict.WRONG_SEQUENCE
    assert core.receive(_cmd(11), 3 * TS, alive=11) is E2EVerdict.RESYNC
    assert core.rejected_counter == 2
    ev = core.advance(4 * TS)
    assert any(e.counter_fault for e in ev)
    fault_table.record(
        "counter fault",
        "repeat and jump beyond the window (core)",
        "rejected and flagged; resync on the next consecutive frame",
    )


def test_counter_window_follows_the_delay_bound(tmp_path: Path) -> None:
    def w(extra: str) -> int:
        scn = load_scenario(scenario_file(tmp_path, extra))
        from hilbench.delay import make_sampler

        return counter_window(scn, make_sampler(scn.delay, ts=scn.ts_s, base_dir=tmp_path))

    assert w("") == 4  # Gaussian, peak 3 Ts
    assert w("faults: {reorder: {p: 0.1, extra_delay_s: 0.05}}\n") == 7
    assert w("sbw: {counter_window: 2}\n") == 2


@pytest.mark.parametrize("reaction", ["hold", "ramp-to-zero"])
def test_timeout_takes_the_safe_reaction_and_recovers(
    tmp_path: Path, reaction: str, fault_table: FaultTable
) -> None:
    core = _core(tmp_path, f"sbw: {{timeout_cycles: 10, safe_reaction: {reaction}}}\n")
    value = 0.08
    k = 0
    for k in range(40):  # commands every cycle: the wheel turns to 0.08 rad
        core.receive(_cmd(k, value), k * TS, alive=k % 16)
        core.advance((k + 1) * TS)
    assert core.reaction is SafeReaction.NONE
    delta0 = core.state.delta
    assert delta0 == pytest.approx(value, abs=2e-3)
    events = []
    for j in range(k + 1, k + 61):  # 60 cycles without a command
        events += core.advance((j + 1) * TS)
    reactions = [e.reaction for e in events]
    first = reactions.index(core.safe_kind)
    assert first == 9  # the 10th cycle start without a valid command
    assert set(reactions[first:]) == {core.safe_kind} and core.safe_reactions == 1
    if reaction == "hold":
        assert core.target == value
        assert core.state.delta == pytest.approx(value, abs=2e-3)
    else:
        assert core.target == 0.0
        assert abs(core.state.delta) < 2e-3
    j += 1
    core.receive(_cmd(j, 0.0), j * TS, alive=j % 16)
    ev = core.advance((j + 1) * TS)
    assert ev[-1].reaction is SafeReaction.NONE and core.reaction is SafeReaction.NONE
    assert core.rejected_counter == 0  # after the gap the guard starts afresh
    fault_table.record(
        f"timeout ({reaction})",
        "10 cycles without a command (core)",
        "safe reaction from the 10th cycle, one entry, ends with the next valid command",
    )


def test_ramp_to_zero_moves_at_the_rate_limit(tmp_path: Path) -> None:
    """From 0.15 rad the wheel returns at the actuator's rate limit, not faster."""
    core = _core(tmp_path, "sbw: {timeout_cycles: 1, safe_reaction: ramp-to-zero}\n")
    for k in range(30):
        core.receive(_cmd(k, 0.15), k * TS, alive=k % 16)
        core.advance((k + 1) * TS)
    start = core.state.delta
    assert isinstance(core.plant, VehiclePlant)
    params = core.plant.params
    rate = params.max_handwheel_rate / params.steering_ratio  # front-wheel rad/s
    seen = []
    for j in range(30, 60):
        core.advance((j + 1) * TS)
        seen.append(core.state.delta)
    assert core.reaction is SafeReaction.RAMP_TO_ZERO
    steps = [a - b for a, b in zip([start, *seen[:-1]], seen, strict=True)]
    assert max(steps) <= 1.1 * rate * TS  # never faster than the rate limit (+ loop overshoot)
    assert abs(seen[-1]) < 2e-3 and math.isfinite(start)
