"""The VCU node: vehicle state and SBW feedback in, one VCU_TargetAngle per period out."""

from __future__ import annotations

import csv
import time
from pathlib import Path
from typing import IO, Any

import can

from hilbench.bus.convert import FeedbackAssembler, StateAssembler, command_to_message
from hilbench.bus.messages import BusMessage, ClockAck, ClockTick, NodeId, NodeState, TickPhase
from hilbench.errors import NodeError
from hilbench.nodes.base import HEARTBEAT_EVERY, Node, Received
from hilbench.scenario.model import Scenario
from hilbench.sim.runner import build_vcu
from hilbench.sim.trace import format_value
from hilbench.vehicle.state import VehicleState

__all__ = ["VCU_COLUMNS", "VcuNode"]

#: Columns of ``vcu.csv``: the VCU's own account of each step (not on the bus).
VCU_COLUMNS = (
    "k",
    "seq",
    "np",
    "nc",
    "delay_bound",
    "tau_est",
    "failed",
    "status",
    "solve_ms",
    "late",
)


class VcuNode(Node):
    node_id = NodeId.VCU
    interest = (
        "CLK_Tick",
        "VEH_Stamp",
        "VEH_Position",
        "VEH_Heading",
        "VEH_Velocity",
        "VEH_Steering",
        "SBW_Status",
        "SBW_StatusEcho",
        "SBW_StatusMailbox",
        "SBW_Arrival",
    )

    def __init__(
        self, scenario: Scenario, bus: can.BusABC, *, out_dir: Path | None = None, **kw: Any
    ) -> None:
        super().__init__(scenario, bus, **kw)
        self.core = build_vcu(scenario)
        self.states = StateAssembler()
        self.feedback = FeedbackAssembler()
        self.latest: VehicleState | None = None
        self._new_state = False
        self._file: IO[str] | None = None
        self._csv: Any = None
        if out_dir is not None:
            self._file = (out_dir / "vcu.csv").open("w", encoding="utf-8", newline="\n")
            self._csv = csv.writer(self._file, lineterminator="\n")
            self._csv.writerow(VCU_COLUMNS)

    def handle(self, rx: Received) -> None:
        msg = rx.msg
        if msg is None:
            return
        st = self.states.add(msg)
        if st is not None:
            self.latest = st
            self._new_state = True
            return
        self.feedback.add(msg)

    def _compute(self, k: int, state: VehicleState, now_s: float | None = None) -> float:
        t0 = time.perf_counter()
        cmd, out = self.core.step(state, self.feedback.take(), now_s=now_s)
        self.feedback.note_sent(cmd)
        self.send(command_to_message(cmd))
        if self._csv is not None:
            self._csv.writerow(
                [
                    format_value(v)
                    for v in (
                        k,
                        cmd.seq,
                        out.np,
                        out.nc,
                        out.delay_bound_steps,
                        out.delay_estimate_s,
                        out.failed,
                    )
                ]
                + [
                    out.status,
                    f"{out.solve_s * 1e3:.4f}",
                    f"{(time.perf_counter() - t0) * 1e3:.4f}",
                ]
            )
        return cmd.sent_s

    def _is_tick(self, phase: TickPhase | None = None) -> Any:
        def accept(m: BusMessage) -> bool:
            return isinstance(m, ClockTick) and (phase is None or m.phase == phase)

        return accept

    def run_lockstep(self) -> None:
        self.ready()
        start = self.wait_for(self._is_tick(TickPhase.START), self.handle, "START from the plant")
        assert isinstance(start, ClockTick)
        self.send(ClockAck(node=NodeId.VCU, tick=start.tick, phase=TickPhase.START))
        self.state = NodeState.RUNNING
        k = 0
        while True:
            tick = self.wait_for(self._is_tick(), self.handle, "CLK_Tick from the plant")
            assert isinstance(tick, ClockTick)
            if tick.phase == TickPhase.STOP:
                return
            if tick.phase != TickPhase.SAMPLE:
                continue
            state = self.latest
            if state is None or not self._new_state:
                raise NodeError(f"VCU: tick {tick.tick} without a complete state sample")
            self._new_state = False
            self._compute(k, state)
            if k % HEARTBEAT_EVERY == 0:
                self.heartbeat()
            self.send(ClockAck(node=NodeId.VCU, tick=tick.tick))
            k += 1

    def run_realtime(self) -> None:
        self.ready()
        self.wait_for(self._is_tick(TickPhase.START), self.handle, "START from the plant")
        t0 = time.time()
        dil = self.scn.clock.dilation
        self.state = NodeState.RUNNING
        k = 0
        last_hb = t0
        deadline = time.monotonic() + self.timeout_s
        while not self.stop_event.is_set():
            rx = self.recv(0.05)
            if rx is None:
                if time.monotonic() > deadline:
                    raise NodeError(f"VCU: no frame from the plant within {self.timeout_s:g} s")
                continue
            deadline = time.monotonic() + self.timeout_s
            if isinstance(rx.msg, ClockTick) and rx.msg.phase == TickPhase.STOP:
                return
            self.handle(rx)
            if self._new_state and self.latest is not None:
                self._new_state = False
                now = (time.time() - t0) / dil
                self._compute(k, self.latest, now_s=now)
                if (time.time() - t0) / dil > self.latest.t + self.scn.ts_s:
                    self.stats.deadline_misses += 1
                k += 1
            if time.time() - last_hb > 0.5:
                last_hb = time.time()
                self.heartbeat()

    def finish(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None
