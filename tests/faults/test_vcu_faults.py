"""The VCU against a scripted plant: stale, missing and corrupted state, stray clock frames,
and commands the bus cannot carry (NaN, out of range)."""

from __future__ import annotations

import csv
import dataclasses
import itertools
import math
import threading
from collections.abc import Callable, Iterator
from pathlib import Path

import can
import pytest

from hilbench.bus import (
    ClockAck,
    ClockTick,
    Codec,
    TickPhase,
    VcuTargetAngle,
    open_bus,
    state_to_messages,
)
from hilbench.control.base import ControlOutput
from hilbench.errors import BusError
from hilbench.nodes import VcuNode
from hilbench.scenario import load_scenario
from hilbench.vehicle.state import VehicleState
from tests.helpers import scenario_file

from .conftest import FaultTable

TS = 0.02
_CHANNELS = itertools.count()

# what the scripted plant does to the state of period k
Mutation = Callable[[int, list[can.Message]], list[can.Message]]


def _state(k: int, t: float | None = None) -> VehicleState:
    t = k * TS if t is None else t
    return VehicleState(t=t, x=-100 + 55.6 * t, y=0.0, psi=0.0, vx=55.6, vy=0.0, r=0.0, delta=0.0)


class ScriptedPlant:
    """Plays the plant's side of the lockstep protocol for a VcuNode on a virtual bus."""

    def __init__(self, bus: can.BusABC) -> None:
        self.bus = bus
        self.codec = Codec()
        self.rx = Codec()
        self.commands: list[VcuTargetAngle] = []

    def send(self, frame: can.Message) -> None:
        self.bus.send(frame)

    def wait_ack(self, tick: int) -> None:
        while True:
            frame = self.bus.recv(10.0)
            assert frame is not None, f"no CLK_Ack_VCU {tick}"
            msg = self.rx.decode(frame)
            if isinstance(msg, VcuTargetAngle):
                self.commands.append(msg)
            if isinstance(msg, ClockAck) and msg.tick == tick:
                return

    def run(
        self, periods: int, mutate: Mutation, before_tick: Callable[[int, ScriptedPlant], None]
    ) -> None:
        self.send(self.codec.encode(ClockTick(0, TickPhase.START)))
        self.wait_ack(0)
        for k in range(periods):
            frames = [self.codec.encode(m) for m in state_to_messages(_state(k), k)]
            for f in mutate(k, frames):
                self.send(f)
            before_tick(k, self)
            self.send(self.codec.encode(ClockTick(k, TickPhase.SAMPLE)))
            self.wait_ack(k)
        self.send(self.codec.encode(ClockTick(periods, TickPhase.STOP)))


@dataclasses.dataclass
class VcuRun:
    node: VcuNode
    plant: ScriptedPlant


def _run_vcu(
    tmp: Path,
    periods: int,
    mutate: Mutation,
    before_tick: Callable[[int, ScriptedPlant], None] | None = None,
    patch: Callable[[VcuNode], None] | None = None,
) -> VcuRun:
    scn = load_scenario(scenario_file(tmp))
    chan = f"vcu-test-{next(_CHANNELS)}"
    vbus, pbus = open_bus("virtual", chan), open_bus("virtual", chan)
    try:
        node = VcuNode(scn, vbus, out_dir=tmp, timeout_s=10.0)
        if patch is not None:
            patch(node)
        plant = ScriptedPlant(pbus)
        errors: list[BaseException] = []

        def target() -> None:
            try:
                node.run()
            except Exception as exc:
                errors.append(exc)

        t = threading.Thread(target=target)
        t.start()
        plant.run(periods, mutate, before_tick or (lambda k, p: None))
        t.join(10.0)
        assert not t.is_alive() and not errors, errors
        return VcuRun(node, plant)
    finally:
        vbus.shutdown()
        pbus.shutdown()


def _flip(frame: can.Message) -> can.Message:
    data = bytearray(frame.data)
    data[0] ^= 0x04
    return can.Message(arbitration_id=frame.arbitration_id, is_extended_id=False, data=data)


def test_bad_missing_and_stale_state_make_the_vcu_hold(
    tmp_path: Path, fault_table: FaultTable
) -> None:
    codec = Codec()

    def mutate(k: int, frames: list[can.Message]) -> list[can.Message]:
        if k == 5:  # one frame with a flipped bit: bad CRC
            return [_flip(f) if i == 2 else f for i, f in enumerate(frames)]
        if k == 8:  # VEH_Steering missing
            return frames[:-1]
        if k == 11:  # a fresh counter but the sample time of period 10: stale
            return [codec.encode(m) for m in state_to_messages(_state(k, t=10 * TS), k)]
        if k == 14:  # the frames of period 13 again (a replay: repeated counters)
            return [codec.encode(m) for m in state_to_messages(_state(13), 13)]
        return frames

    run = _run_vcu(tmp_path, 20, mutate)
    cmds = run.plant.commands
    assert [c.seq for c in cmds] == list(range(20))
    assert run.node.state_holds == 4
    for k in (5, 8, 11, 14):
        assert cmds[k].angle == cmds[k - 1].angle  # held, not computed
    assert run.node.states.rejected >= 7  # the flipped frame, the replayed six
    assert run.node.states.stale == 1
    fault_table.record(
        "stale/missing state",
        "bad CRC, missing frame, stale time, replay (VCU node)",
        "VCU holds its last command, counted (4 of 4)",
    )


def test_stray_clock_frames_do_not_advance_the_vcu(tmp_path: Path, fault_table: FaultTable) -> None:
    forger = Codec()

    def before_tick(k: int, plant: ScriptedPlant) -> None:
        if k in (3, 7):
            # valid CRC, wrong tick index
            frames = [forger.encode(ClockTick(k + 5, TickPhase.SAMPLE))]
            # valid CRC, right tick index, implausible counter (8 ahead of the genuine one)
            frames.append(forger.encode(ClockTick(k, TickPhase.SAMPLE, alive=(k + 1 + 8) % 16)))
            # bad CRC, right index, STOP
            frames.append(_flip(forger.encode(ClockTick(k, TickPhase.STOP))))
            for f in frames:
                plant.send(f)

    run = _run_vcu(tmp_path, 12, lambda k, f: f, before_tick)
    assert [c.seq for c in run.plant.commands] == list(range(12))  # one command per tick
    assert run.node.state_holds == 0
    # the two bad-CRC STOPs and the two implausible counters are refused by the E2E check; a
    # wrong tick index is refused by the protocol (and by its counter when implausible too)
    assert run.node.stats.crc_errors == 2 and 2 <= run.node.stats.counter_errors <= 4
    fault_table.record(
        "stray clock frames",
        "wrong tick index, implausible counter, bad CRC (VCU node)",
        "ignored: one command per genuine tick",
    )


def test_the_encoder_refuses_nan_and_out_of_range_angles() -> None:
    codec = Codec()
    for bad in (math.nan, math.inf, 1.5, -3.0):
        with pytest.raises(BusError, match=r"VCU_TargetAngle\.TargetAngle"):
            codec.encode(VcuTargetAngle(1, bad, 0.0))


def _poison(values: dict[int, float]) -> Callable[[VcuNode], None]:
    def patch(node: VcuNode) -> None:
        inner = node.core.controller.step
        calls = itertools.count()

        def step(*args: object, **kw: object) -> ControlOutput:
            out = inner(*args, **kw)  # type: ignore[arg-type]
            k = next(calls)
            return dataclasses.replace(out, delta=values[k]) if k in values else out

        node.core.controller.step = step  # type: ignore[method-assign]

    return patch


def test_a_command_the_bus_cannot_carry_is_replaced(
    tmp_path: Path, fault_table: FaultTable
) -> None:
    poison = {4: math.nan, 6: 5.0, 7: -math.inf, 9: -2.0}
    run = _run_vcu(tmp_path, 12, lambda k, f: f, patch=_poison(poison))
    cmds = run.plant.commands
    assert [c.seq for c in cmds] == list(range(12))
    assert all(math.isfinite(c.angle) and abs(c.angle) <= 1.0 for c in cmds)
    assert cmds[4].angle == cmds[3].angle  # NaN: hold
    assert cmds[6].angle == 1.0 and cmds[7].angle == 1.0  # clip, then hold the clipped value
    assert cmds[9].angle == -1.0
    assert run.node.command_fallbacks == 4
    fault_table.record(
        "NaN / out-of-range command",
        "NaN, +inf, -inf, 5 rad, -2 rad (VCU node)",
        "encoder refuses (BusError); fallback sent (hold / clip), counted 4 of 4",
    )


@pytest.fixture(autouse=True)
def _no_leftover_threads() -> Iterator[None]:
    before = set(threading.enumerate())
    yield
    left = [t for t in threading.enumerate() if t not in before and t.is_alive()]
    assert not left, left


def test_fallback_is_the_same_in_the_simulation_and_on_the_bench(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, fault_table: FaultTable
) -> None:
    from hilbench.control.predictive import PredictiveController
    from hilbench.nodes import run_bench
    from hilbench.sim.runner import simulate

    inner = PredictiveController.step
    calls: dict[int, int] = {}
    poison = {20: math.nan, 21: 3.0, 40: -math.inf}

    def step(self: PredictiveController, *args: object, **kw: object) -> ControlOutput:
        out = inner(self, *args, **kw)  # type: ignore[arg-type]
        k = calls[id(self)] = calls.get(id(self), -1) + 1
        return dataclasses.replace(out, delta=poison[k]) if k in poison else out

    monkeypatch.setattr(PredictiveController, "step", step)
    scn = load_scenario(scenario_file(tmp_path, duration=1.0))
    sim = simulate(scn, base_dir=tmp_path, out_dir=tmp_path / "sim", bus_quantisation=True)
    bench = run_bench(scn, out_dir=tmp_path / "bench", base_dir=tmp_path, interface="virtual")
    assert sim.out_dir is not None
    for m in (sim.metrics, bench.metrics):
        faults = m["faults"]
        assert isinstance(faults, dict) and faults["command_fallbacks"] == 3

    def cmds(p: Path) -> list[str]:
        with (p / "trace.csv").open() as fh:
            return [r["cmd"] for r in csv.DictReader(fh)]

    assert cmds(sim.out_dir) == cmds(bench.out_dir)
    fault_table.record(
        "NaN / out-of-range command",
        "3 poisoned controller outputs, sim vs bench (virtual)",
        "same fallback commands in both, counted in metrics.json",
    )
