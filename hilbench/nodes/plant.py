"""The SBW + plant node: the vehicle, the SBW mailbox, and (in lockstep) the clock master.

Every SBW_TargetAngle goes to the core with its E2E verdict (CRC, alive counter): the core
rejects and counts bad ones, runs the timeout and the safe reaction (docs/faults.md).  The
latch reports carry the CrcFault/CounterFault flags of their cycle; SBW_Fault goes out after
the latches of a turn (lockstep) or a cycle (realtime) whenever its counts changed.
"""

from __future__ import annotations

import threading
import time
from collections import OrderedDict
from pathlib import Path
from typing import Any

import can

from hilbench.bus.domain import (
    StreamGuards,
    arrival_to_message,
    latch_to_messages,
    message_to_command,
    state_to_messages,
)
from hilbench.bus.messages import (
    BusMessage,
    ClockAck,
    ClockTick,
    GwDiag,
    NodeId,
    NodeState,
    SafeReaction,
    SbwFault,
    SbwTargetAngle,
    TickPhase,
    VcuTargetAngle,
)
from hilbench.core.build import build_injector, build_sbw, max_steps, warm_up_sbw
from hilbench.core.cores import LatchEvent
from hilbench.core.timed import PlantTimedBench, build_network
from hilbench.core.wirelog import WireLog
from hilbench.delay.types import ArrivalReport, Command
from hilbench.errors import NodeError
from hilbench.nodes.base import HEARTBEAT_EVERY, Node, Received, clock_frame
from hilbench.scenario.model import Scenario
from hilbench.track.projection import RunProgress

_DIAG_HISTORY = 256  # GW_Diag delays kept (by wire seq) for the arrival times of forwards

__all__ = ["PlantNode"]


class PlantNode(Node):
    """In lockstep the plant is the clock master: it starts when ``go`` is set."""

    node_id = NodeId.SBW
    interest: tuple[str, ...] = ("CLK_Ack_GW", "GW_Diag", "SBW_TargetAngle")

    def __init__(
        self,
        scenario: Scenario,
        bus: can.BusABC,
        *,
        go: threading.Event | None = None,
        progress: Any = None,
        base_dir: Path | None = None,
        network_log: Path | None = None,
        **kw: Any,
    ) -> None:
        lockstep = scenario.clock.mode == "lockstep"
        timed = lockstep and scenario.bus.timing is not None
        if timed:  # the timed bus reads the VCU's commands too (its turn's frames)
            self.interest = (*PlantNode.interest, "VCU_TargetAngle")
        super().__init__(scenario, bus, **kw)
        self.base_dir = base_dir
        self.core, self.track, self.params = build_sbw(scenario, base_dir=base_dir)
        self.timed: PlantTimedBench | None = None
        self.wire_log: WireLog | None = None
        """Lockstep with ``bus.timing``: the bus with timing of its own (docs/network.md)."""
        if timed:
            from hilbench.network.plan import check_network

            net = build_network(
                scenario, self.codec, check_network(scenario, base_dir), base_dir=base_dir
            )
            if net is not None:
                self.timed = PlantTimedBench(net, self.core, build_injector(scenario, self.codec))
                if network_log is not None:  # the modelled bus's own record
                    self.wire_log = WireLog(network_log)
                    net.medium.tap = self.wire_log
        self._turn_commands: list[Command] = []
        self.vcu_guards = StreamGuards()
        self._vcu_seq_ref = 0
        self._vcu_t_ref = 0.0
        self.n_max = max_steps(scenario, self.track)
        self._progress = RunProgress(self.track)  # the run's end: s_end on the path
        self.go = go if go is not None else threading.Event()
        self.progress = progress
        self._diag: OrderedDict[int, float] = OrderedDict()
        self.diag_guards = StreamGuards()
        self._faults_sent = (0, 0, 0, SafeReaction.NONE)
        self._seq_ref = 0
        self._t_ref = 0.0
        self._realtime_now: Any = None
        self.periods = 0
        self.run_wall_s = 0.0
        """Wall time from the start of the run to STOP, s."""
        self.external_vcu = "vcu" in scenario.bus.external
        self.external_seen: str | None = None
        """External VCU: the frame that announced it (HB_VCU or VCU_TargetAngle)."""

    def report_stats(self) -> dict[str, Any]:
        out = super().report_stats()
        crc, counter, safe, _ = self.core.fault_state()
        out["periods"] = self.periods
        out["run_wall_s"] = self.run_wall_s
        out["rejected_crc"] = crc
        out["rejected_counter"] = counter
        out["safe_reactions"] = safe
        if self.timed is not None:
            out["network"] = self.timed.net.summary()
        return out

    def finish(self) -> None:
        super().finish()
        try:
            self.core.plant.close()
        finally:
            if self.wire_log is not None:
                self.wire_log.close()

    def handle(self, rx: Received) -> None:
        msg = rx.msg
        if isinstance(msg, GwDiag):
            if self.diag_guards.judge(msg):
                if self.timed is not None:
                    self.timed.drawn_gateway.drawn(msg.seq, msg.delay_s, msg.fault)
                self._diag[msg.seq] = msg.delay_s
                self._diag.move_to_end(msg.seq)
                while len(self._diag) > _DIAG_HISTORY:
                    self._diag.popitem(last=False)
        elif isinstance(msg, SbwTargetAngle):
            if self.timed is None:
                self._target(msg)
            elif msg.e2e is not None and not msg.e2e.crc_ok and self.scn.faults.corrupt is None:
                # not the gateway's (it corrupts nothing here; the copies it corrupts are on
                # the medium): a rejection as without timing
                self._target(msg)
        elif isinstance(msg, VcuTargetAngle) and self.timed is not None:
            verdict = self.vcu_guards.check(msg)
            self.vcu_guards.update(msg, verdict)
            if verdict.accepted:
                cmd = message_to_command(
                    msg, seq_reference=self._vcu_seq_ref, time_reference_s=self._vcu_t_ref
                )
                self._vcu_seq_ref, self._vcu_t_ref = cmd.seq, cmd.sent_s
                self._turn_commands.append(cmd)

    def _target(self, msg: SbwTargetAngle) -> None:
        if msg.e2e is not None and not msg.e2e.crc_ok:
            # nothing in a corrupted frame can be trusted; the core counts the rejection
            self.core.receive(Command(seq=-1, value=0.0, sent_s=0.0), 0.0, crc_ok=False)
            return
        cmd = message_to_command(msg, seq_reference=self._seq_ref, time_reference_s=self._t_ref)
        self._seq_ref, self._t_ref = cmd.seq, cmd.sent_s
        if self._realtime_now is not None:
            arrival = self._realtime_now()
        else:
            # virtual time: the frame arrives at its release time, sent + applied delay
            arrival = cmd.sent_s + self._diag.get(msg.seq, 0.0)
        self.core.receive(cmd, arrival, alive=msg.alive)

    def _report(self, events: list[LatchEvent]) -> None:
        for ev in events:
            for a in ev.arrivals:
                self.send(arrival_to_message(a))
            self._send_latch(ev)
        self._send_faults()

    def _send_latch(self, ev: LatchEvent) -> None:
        faults = {"crc_fault": ev.crc_fault, "counter_fault": ev.counter_fault}
        for m in latch_to_messages(ev.latch, **faults):
            self.send(m)

    def _timed_turn(self, k: int, t1: float) -> None:
        """Lockstep on the timed bus: the turn's commands onto the medium, the SBW's cycles
        to ``t1``, and the reports the medium has delivered by ``t1`` onto the host bus (the
        rest follow in the turn in which they are delivered)."""
        timed = self.timed
        assert timed is not None
        for cmd in self._turn_commands:
            timed.command(k, cmd, k * self.scn.ts_s)
        self._turn_commands.clear()
        timed.advance(t1)
        for item in timed.take_reports():
            if isinstance(item, ArrivalReport):
                self.send(arrival_to_message(item))
            else:
                self._send_latch(item)
        self._send_faults()

    def _send_faults(self) -> None:
        state = self.core.fault_state()
        if state != self._faults_sent:
            self._faults_sent = state
            crc, counter, safe, reaction = state
            self.send(
                SbwFault(
                    rejected_crc=crc,
                    rejected_counter=counter,
                    safe_reactions=safe,
                    reaction=reaction,
                )
            )

    def _publish_state(self, k: int) -> None:
        for m in state_to_messages(self.core.state, k % 256):
            self.send(m)

    def _done(self, k: int) -> bool:
        st = self.core.state
        return k >= self.n_max or self._progress.reached(st.x, st.y)

    def await_external(self) -> None:
        """External VCU: before START, wait (``bus.external_start_s``) for its first frame.

        Any HB_VCU or VCU_TargetAngle frame with a good CRC announces it; nothing else of the
        run has been sent yet.  The plant's receive filter is widened for the wait only.
        """
        if not self.external_vcu:
            return
        names = ("HB_VCU", "VCU_TargetAngle")
        ids = sorted({self.codec.frame_id(n) for n in (*(self.interest or ()), *names)})
        self.bus.set_filters([{"can_id": i, "can_mask": 0x7FF, "extended": False} for i in ids])
        limit = self.scn.bus.external_start_s
        end = time.monotonic() + limit
        try:
            while self.external_seen is None:
                self.check_alive("the external VCU")
                left = end - time.monotonic()
                if left <= 0:
                    raise NodeError(
                        f"plant: no external VCU on the bus: neither HB_VCU nor "
                        f"VCU_TargetAngle within {limit:g} s (bus.external_start_s; start the "
                        "VCU once the run directory has rendezvous.json: docs/can.md, "
                        "'External VCU')"
                    )
                rx = self.recv(min(left, 0.2))
                if rx is None or rx.msg is None:
                    continue
                name = rx.msg.frame_name()
                e2e = getattr(rx.msg, "e2e", None)
                if name in names and (e2e is None or e2e.crc_ok):
                    self.external_seen = name
        finally:
            ids = sorted({self.codec.frame_id(n) for n in self.interest or ()})
            self.bus.set_filters([{"can_id": i, "can_mask": 0x7FF, "extended": False} for i in ids])

    def _await_go(self) -> None:
        """Say READY, wait for the launcher's GO, then for an external VCU (if any)."""
        self.ready()
        while not self.go.wait(0.2):  # the launcher sends GO once every node is up
            self.check_alive("GO from the launcher")
        self.await_external()

    def run_lockstep(self) -> None:
        ts = self.scn.ts_s
        self._await_go()
        t_run = time.monotonic()
        self.send(ClockTick(tick=0, phase=TickPhase.START))

        def gw_ack(tick: int, phase: TickPhase) -> Any:
            def accept(m: BusMessage) -> bool:
                return clock_frame(m, ClockAck, tick=tick, phases=(phase,), node=NodeId.GW)

            return accept

        # no wall-clock limit of its own: an external VCU's silence is the gateway's error
        # (bus.external_timeout_s); a node that dies or stalls is the launcher's
        start_ack = gw_ack(0, TickPhase.START)
        self.wait_for(start_ack, self.handle, "the gateway's START acknowledgement")
        self.state = NodeState.RUNNING
        k = 0
        try:
            while not self._done(k):
                if self.timed is not None:
                    self.timed.begin(k, k * ts, (k + 1) * ts)
                if k % HEARTBEAT_EVERY == 0:
                    self.heartbeat()
                self._publish_state(k)
                self.send(ClockTick(tick=k, phase=TickPhase.SAMPLE))
                self.wait_for(
                    gw_ack(k, TickPhase.SAMPLE),
                    self.handle,
                    f"CLK_Ack {k} from the gateway",
                )
                if self.timed is None:
                    self._report(self.core.advance((k + 1) * ts))
                else:
                    self._timed_turn(k, (k + 1) * ts)
                k += 1
                self.periods = k
                if self.progress is not None:
                    self.progress(k, self.n_max, self.core.state)
        finally:
            self.send(ClockTick(tick=k, phase=TickPhase.STOP))
            self.run_wall_s = time.monotonic() - t_run

    def run_realtime(self) -> None:
        ts = self.scn.ts_s
        dil = self.scn.clock.factor
        clock = self.core.clock
        # the first period's one-time costs (kernel load, first encodes) before READY
        warm_up_sbw(self.scn, self.codec, base_dir=self.base_dir)
        self._await_go()
        t0 = time.time()
        self._realtime_now = lambda: (time.time() - t0) / dil
        self.send(ClockTick(tick=0, phase=TickPhase.START))
        self.state = NodeState.RUNNING
        k = 0
        j = clock.index_at_or_after(0.0)
        tol = 0.1 * min(ts, self.scn.sbw_cycle_s) * dil  # a deadline is missed 10 % late
        self.start_beats(t0, dil)
        prev_event, step = 0.0, "start"
        cpu_wake = time.thread_time()
        try:
            while not self._done(k) and not self.stop_event.is_set():
                t_sample, t_cycle = k * ts, clock.start(j)
                event = min(t_sample, t_cycle)
                wall = t0 + event * dil
                work = time.thread_time() - cpu_wake  # the last step's own work, before waiting
                w0 = time.time()
                self.wait_until(wall, self.handle)
                seen = time.time()
                self.cost("work", work)
                self.cost("wait", seen - w0)
                self.cost("late", seen - wall)
                if seen - wall > tol:
                    self.missed(
                        event,
                        deadline=wall,
                        seen=seen,
                        budget_s=(event - prev_event) * dil,
                        work_cpu_s=work,
                        step=step,
                        tol_s=tol,
                    )
                cpu_wake = time.thread_time()
                self.core.integrate_to(event)
                step = f"integrate to {event:.6g} s"
                if event == t_sample:
                    self._publish_state(k)
                    step += " + publish state"
                    k += 1
                    self.periods = k
                    if self.progress is not None:
                        self.progress(k, self.n_max, self.core.state)
                if event == t_cycle:
                    self._report([self.core.latch_now()])
                    step += " + latch"
                    j += 1
                if self.beat():
                    step += " + heartbeat"
                prev_event = event
            if not self.stop_event.is_set():
                # the run ends with its last period: the command on the last state is due by
                # the next sample, so STOP (and the nodes' exit) comes no earlier than that
                self.wait_until(t0 + k * ts * dil, self.handle)
        finally:
            self.send(ClockTick(tick=k, phase=TickPhase.STOP))
            self.run_wall_s = time.time() - t0
