"""The gateway node: delays VCU_TargetAngle frames, injects faults, forwards them.

The delay, the faults and the release order all come from the pure ``GatewayCore`` (so the
in-process simulation does exactly the same); this node only moves bytes.  A forwarded frame
is the VCU's payload under the SBW_TargetAngle ID (``Codec.forward``), with the core's bit
flips applied when it corrupts that copy.  Per command the gateway sends GW_Diag frames: one
with FaultCode NONE, or one per injected fault (all carrying the applied delay).  In lockstep
they go out in the gateway's turn (after CLK_Ack_VCU), never in reaction to the command frame
itself, so their place in the log is deterministic.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import can

from hilbench.bus.domain import StreamGuards, message_to_command
from hilbench.bus.messages import (
    BusMessage,
    ClockAck,
    ClockTick,
    GwDiag,
    GwFault,
    NodeId,
    NodeState,
    TickPhase,
    VcuTargetAngle,
)
from hilbench.core.build import build_gateway, warm_up_gateway
from hilbench.core.cores import Forward, GatewayDecision
from hilbench.faults.corrupt import apply_flips
from hilbench.metrics.sketch import QuantileSketch
from hilbench.nodes.base import HEARTBEAT_EVERY, Node, Received, clock_frame
from hilbench.scenario.model import Scenario

__all__ = ["EXTERNAL_HINT", "GatewayNode", "diag_messages"]

#: The end of a timeout message about the external VCU: where its contract is.
EXTERNAL_HINT = (
    " (bus.external_timeout_s; an external VCU must answer every CLK_Tick SAMPLE with "
    "VCU_TargetAngle then CLK_Ack_VCU: docs/can.md, 'External VCU')"
)


def diag_messages(decision: GatewayDecision) -> list[GwDiag]:
    """The GW_Diag frames of one command: FaultCode NONE, or one per injected fault."""
    seq, delay = decision.cmd.seq, decision.delay_s
    faults = decision.faults or (GwFault.NONE,)
    return [GwDiag(seq=seq, delay_s=delay, fault=f) for f in faults]


class GatewayNode(Node):
    node_id = NodeId.GW
    interest = ("CLK_Tick", "CLK_Ack_VCU", "VCU_TargetAngle")

    def __init__(
        self, scenario: Scenario, bus: can.BusABC, *, base_dir: Path | None = None, **kw: Any
    ) -> None:
        super().__init__(scenario, bus, **kw)
        self.base_dir = base_dir
        self.core = build_gateway(scenario, base_dir=base_dir, codec=self.codec)
        self.commands = StreamGuards()
        self._frames: dict[int, can.Message] = {}
        self._diag: list[GwDiag] = []
        self._seq_ref = 0
        self._t_ref = 0.0
        self._realtime = False
        self.external_vcu = "vcu" in scenario.bus.external
        self.release_error = QuantileSketch()
        """Realtime: actual minus intended release time, wall seconds (>= 0 mostly)."""

    @property
    def injected(self) -> dict[str, int]:
        return self.core.injected

    def handle(self, rx: Received) -> None:
        msg = rx.msg
        if not isinstance(msg, VcuTargetAngle):
            return
        verdict = self.commands.check(msg)
        self.commands.update(msg, verdict)
        if not verdict.accepted:
            self.count_refusal(msg.e2e is None or msg.e2e.crc_ok)
            return
        cmd = message_to_command(msg, seq_reference=self._seq_ref, time_reference_s=self._t_ref)
        self._seq_ref, self._t_ref = cmd.seq, cmd.sent_s
        decision = self.core.decide(cmd)
        for fwd in decision.forwards:
            self._frames[fwd.order] = rx.frame
        if self._realtime:
            for d in diag_messages(decision):
                self.send(d)
        else:
            self._diag.extend(diag_messages(decision))

    def _forward(self, fwd: Forward) -> None:
        out = self.codec.forward(self._frames.pop(fwd.order))
        if fwd.plan.flips:
            out.data = bytearray(apply_flips(bytes(out.data), fwd.plan.flips))
        self.send_frame(out, name="SBW_TargetAngle")

    def report_stats(self) -> dict[str, Any]:
        out = super().report_stats()
        out["injected"] = self.injected
        if self.release_error.count:
            out["release_error_ms"] = {
                "p50": 1e3 * (self.release_error.quantile(0.5) or 0.0),
                "p99": 1e3 * (self.release_error.quantile(0.99) or 0.0),
                "max": 1e3 * (self.release_error.max or 0.0),
            }
        return out

    def run_lockstep(self) -> None:
        ts = self.scn.ts_s
        self.ready()

        def vcu_start(m: BusMessage) -> bool:
            return clock_frame(m, ClockAck, tick=0, phases=(TickPhase.START,), node=NodeId.VCU)

        # no wall-clock limit: the plant first waits for an external VCU to show up (its
        # bus.external_start_s); the launcher watches every node meanwhile
        who = "the external VCU" if self.external_vcu else "the VCU"
        self.wait_for(vcu_start, self.handle, f"START acknowledgement from {who}")
        self.send(ClockAck(node=NodeId.GW, tick=0, phase=TickPhase.START))
        self.state = NodeState.RUNNING
        k = 0
        while True:

            def turn(m: BusMessage, k: int = k) -> bool:
                return clock_frame(
                    m, ClockAck, tick=k, phases=(TickPhase.SAMPLE,), node=NodeId.VCU
                ) or clock_frame(m, ClockTick, tick=k, phases=(TickPhase.STOP,))

            if self.external_vcu:
                # the external VCU's limit runs from the plant's SAMPLE tick, not from this
                # node's last acknowledgement: the plant's own period (its first one loads the
                # compiled kernels: seconds in the VM) is the launcher's to watch, not the VCU's
                def sample(m: BusMessage, k: int = k) -> bool:
                    phases = (TickPhase.SAMPLE, TickPhase.STOP)
                    return clock_frame(m, ClockTick, tick=k, phases=phases)

                msg = self.wait_for(sample, self.handle, f"CLK_Tick SAMPLE {k} from the plant")
                if isinstance(msg, ClockTick) and msg.phase is TickPhase.STOP:
                    return
                msg = self.wait_for(
                    turn,
                    self.handle,
                    f"CLK_Ack_VCU for tick {k} from the external VCU",
                    timeout_s=self.scn.bus.external_timeout_s,
                    hint=EXTERNAL_HINT,
                )
            else:
                msg = self.wait_for(turn, self.handle, f"CLK_Ack {k} from the VCU")
            if isinstance(msg, ClockTick):
                return
            for d in self._diag:
                self.send(d)
            self._diag.clear()
            for fwd in self.core.release_before((k + 1) * ts):
                self._forward(fwd)
            if k % HEARTBEAT_EVERY == 0:
                self.heartbeat()
            self.send(ClockAck(node=NodeId.GW, tick=k))
            k += 1

    def run_realtime(self) -> None:
        self._realtime = True
        warm_up_gateway(self.scn, self.codec, base_dir=self.base_dir)  # before READY
        t0 = self.await_start(self.handle)
        dil = self.scn.clock.factor
        self.state = NodeState.RUNNING
        self.start_beats(t0, dil)
        while not self.stop_event.is_set():
            now = time.time()
            nxt = self.core.next_release()
            due = t0 + nxt * dil if nxt is not None else now + 0.05
            if due <= now:
                fwd = self.core.pop_due()
                self._forward(fwd)
                self.release_error.add(max(time.time() - (t0 + fwd.release_s * dil), 0.0))
                continue
            left = due - now
            if self.gc_every_s and left > 0.004 and time.monotonic() >= self._gc_due:
                self.collect_garbage()
                continue
            # hybrid wait: block until spin_s before the release, then poll
            rx = self.recv(min(left - self.spin_s, 0.05)) if left > self.spin_s else self.recv(0.0)
            if rx is not None and rx.msg is not None:
                msg = rx.msg
                if isinstance(msg, ClockTick | ClockAck):
                    if self.is_stop(msg):
                        return
                elif isinstance(msg, VcuTargetAngle):
                    self.handle(rx)
            self.beat()
