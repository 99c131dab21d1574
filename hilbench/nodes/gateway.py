"""The gateway node: delays VCU_TargetAngle frames and forwards them unchanged."""

from __future__ import annotations

import heapq
import time
from pathlib import Path
from typing import Any

import can

from hilbench.bus.convert import message_to_command
from hilbench.bus.messages import (
    ClockAck,
    ClockTick,
    GwDiag,
    NodeId,
    NodeState,
    TickPhase,
    VcuTargetAngle,
)
from hilbench.delay.clock import TIME_TOL_S
from hilbench.errors import NodeError
from hilbench.metrics.sketch import QuantileSketch
from hilbench.nodes.base import HEARTBEAT_EVERY, Node, Received
from hilbench.scenario.model import Scenario
from hilbench.sim.runner import build_gateway

__all__ = ["GatewayNode"]


class GatewayNode(Node):
    node_id = NodeId.GW
    interest = ("CLK_Tick", "CLK_Ack_VCU", "VCU_TargetAngle")

    def __init__(
        self, scenario: Scenario, bus: can.BusABC, *, base_dir: Path | None = None, **kw: Any
    ) -> None:
        super().__init__(scenario, bus, **kw)
        self.core = build_gateway(scenario, base_dir=base_dir)
        self._queue: list[tuple[float, int, can.Message]] = []
        self._order = 0
        self._seq_ref = 0
        self._t_ref = 0.0
        self.release_error = QuantileSketch()
        """Realtime: actual minus intended release time, wall seconds (>= 0 mostly)."""

    def handle(self, rx: Received) -> None:
        msg = rx.msg
        if not isinstance(msg, VcuTargetAngle):
            return
        cmd = message_to_command(msg, seq_reference=self._seq_ref, time_reference_s=self._t_ref)
        self._seq_ref, self._t_ref = cmd.seq, cmd.sent_s
        release, drawn = self.core.on_command(cmd)
        self.send(GwDiag(seq=cmd.seq, delay_s=drawn))
        heapq.heappush(self._queue, (release, self._order, rx.frame))
        self._order += 1

    def _release_before(self, t: float) -> None:
        while self._queue and self._queue[0][0] < t - TIME_TOL_S:
            _, _, frame = heapq.heappop(self._queue)
            self.send_frame(self.codec.forward(frame), name="SBW_TargetAngle")

    def run_lockstep(self) -> None:
        ts = self.scn.ts_s
        self.ready()

        def vcu_start(m: object) -> bool:
            return isinstance(m, ClockAck) and m.node == NodeId.VCU and m.phase == TickPhase.START

        start = self.wait_for(vcu_start, self.handle, "the VCU's START acknowledgement")
        assert isinstance(start, ClockAck)
        self.send(ClockAck(node=NodeId.GW, tick=start.tick, phase=TickPhase.START))
        self.state = NodeState.RUNNING
        k = 0

        def turn(m: object) -> bool:
            return (isinstance(m, ClockAck) and m.node == NodeId.VCU) or (
                isinstance(m, ClockTick) and m.phase == TickPhase.STOP
            )

        while True:
            msg = self.wait_for(turn, self.handle, "CLK_Ack from the VCU")
            if isinstance(msg, ClockTick):
                return
            assert isinstance(msg, ClockAck)
            self._release_before((k + 1) * ts)
            if k % HEARTBEAT_EVERY == 0:
                self.heartbeat()
            self.send(ClockAck(node=NodeId.GW, tick=msg.tick))
            k += 1

    def run_realtime(self) -> None:
        self.ready()

        def started(m: object) -> bool:
            return isinstance(m, ClockTick) and m.phase == TickPhase.START

        self.wait_for(started, self.handle, "START from the plant")
        t0 = time.time()
        dil = self.scn.clock.dilation
        self.state = NodeState.RUNNING
        last_hb = t0
        last_rx = time.monotonic()
        while not self.stop_event.is_set():
            now = time.time()
            due = t0 + self._queue[0][0] * dil if self._queue else now + 0.05
            if due <= now:
                release, _, frame = heapq.heappop(self._queue)
                self.send_frame(self.codec.forward(frame), name="SBW_TargetAngle")
                self.release_error.add(max(time.time() - (t0 + release * dil), 0.0))
                continue
            rx = self.recv(min(due - now, 0.05))
            if rx is None:
                if time.monotonic() - last_rx > self.timeout_s:
                    raise NodeError(f"GW: no frame within {self.timeout_s:g} s")
                continue
            last_rx = time.monotonic()
            if isinstance(rx.msg, ClockTick) and rx.msg.phase == TickPhase.STOP:
                return
            self.handle(rx)
            if now - last_hb > 0.5:
                last_hb = now
                self.heartbeat()
