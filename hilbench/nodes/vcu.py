"""The VCU node: vehicle state and SBW feedback in, one VCU_TargetAngle per period out.

Stale or missing state (docs/faults.md): the state frames are judged by the assembler's
guards (bad CRC, counter jump) and a complete sample must advance the sample time.  When a
period has no fresh valid sample -- in lockstep at its CLK_Tick, in realtime a whole period
after the sample was due -- the VCU holds: it sends its last command again under a new seq
(counted in ``state_holds``) instead of computing from a stale state.  A command the bus
cannot carry (NaN, out of the DBC range) is refused by the encoder (BusError); the VCU then
sends the core's fallback (clip, or hold for NaN), counted in ``command_fallbacks``.
"""

from __future__ import annotations

import contextlib
import csv
import time
from pathlib import Path
from typing import IO, Any

import can

from hilbench import kernels
from hilbench.bus.domain import FeedbackAssembler, StateAssembler, command_to_message
from hilbench.bus.messages import BusMessage, ClockAck, ClockTick, NodeId, NodeState, TickPhase
from hilbench.control.base import ControlOutput
from hilbench.control.plugin import GuardedController
from hilbench.core.build import build_vcu, warm_up_vcu
from hilbench.core.trace import format_value
from hilbench.core.watchdog import ControllerHungError, StepWatchdog
from hilbench.delay.types import Command
from hilbench.errors import BusError
from hilbench.nodes.base import HEARTBEAT_EVERY, Node, Received, clock_frame
from hilbench.scenario.model import Scenario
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

_SAMPLE_PHASES = (TickPhase.SAMPLE, TickPhase.RELEASE, TickPhase.STOP)


class VcuNode(Node):
    node_id = NodeId.VCU
    interest = (
        "CLK_Tick",
        "VEH_Stamp",
        "VEH_Position",
        "VEH_Heading",
        "VEH_Velocity",
        "VEH_Lateral",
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
        self.hung: str | None = None
        """The watchdog's message once a plugin step hung (the launcher fails the run)."""
        plugin = scenario.controller.kind == "plugin"
        self.watchdog = StepWatchdog(
            scenario.controller.guard.hang_s if plugin else None, on_hang=self._on_hang
        )
        self.states = StateAssembler()
        self.feedback = FeedbackAssembler()
        self.latest: VehicleState | None = None
        self._new_state = False
        self._file: IO[str] | None = None
        self._csv: Any = None
        if out_dir is not None:
            self._file = (out_dir / "vcu.csv").open(
                "w", encoding="utf-8", newline="\n", buffering=1
            )  # line-buffered: the live view follows it
            self._csv = csv.writer(self._file, lineterminator="\n")
            self._csv.writerow(VCU_COLUMNS)

    def _on_hang(self, why: str) -> None:
        self.hung = why

    @property
    def state_holds(self) -> int:
        return self.core.holds

    @property
    def command_fallbacks(self) -> int:
        return self.core.fallbacks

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

    def _send_command(self, cmd: Command) -> Command:
        """Send ``cmd``; if the encoder refuses it, send the core's fallback instead."""
        try:
            self.send(command_to_message(cmd))
        except BusError:
            cmd = self.core.fallback(cmd)
            self.send(command_to_message(cmd))
        self.feedback.note_sent(cmd)
        return cmd

    def _log(self, k: int, cmd: Command, out: ControlOutput, t0: float) -> None:
        if self._csv is None:
            return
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

    def _compute(self, k: int, state: VehicleState, now_s: float | None = None) -> float:
        t0 = time.perf_counter()
        with self.watchdog.step(k):
            cmd, out = self.core.step(state, self.feedback.take(), now_s=now_s)
        cmd = self._send_command(cmd)
        self._log(k, cmd, out, t0)
        return cmd.sent_s

    def _hold(self, now_s: float) -> None:
        self._send_command(self.core.hold(now_s))

    def _warm_up(self) -> None:
        """One throwaway step (core.build.warm_up_vcu) under the watchdog, as step 0."""
        try:
            with self.watchdog.step(0):
                warm_up_vcu(self.scn)
        except ControllerHungError:
            raise
        except Exception:  # the run's own step meets it again and handles it
            return

    def run_lockstep(self) -> None:
        if kernels.enabled() and self.scn.controller.kind != "plugin":
            # the compiled kernels load from numba's cache on their first call (~1 s of CPU
            # in a fresh process, importing scipy.linalg among others): before READY, not in
            # the first period.  Not for a plugin, whose module may count or keep its calls.
            with contextlib.suppress(Exception):
                warm_up_vcu(self.scn)
        self.ready()

        def started(m: BusMessage) -> bool:
            return clock_frame(m, ClockTick, tick=0, phases=(TickPhase.START,))

        self.wait_for(started, self.handle, "START from the plant")
        self.send(ClockAck(node=NodeId.VCU, tick=0, phase=TickPhase.START))
        self.state = NodeState.RUNNING
        k = 0
        while True:

            def turn(m: BusMessage, k: int = k) -> bool:
                return clock_frame(m, ClockTick, tick=k, phases=_SAMPLE_PHASES)

            tick = self.wait_for(turn, self.handle, f"CLK_Tick {k} from the plant")
            assert isinstance(tick, ClockTick)
            if tick.phase == TickPhase.STOP:
                return
            if tick.phase != TickPhase.SAMPLE:
                continue
            if self.latest is not None and self._new_state:
                self._new_state = False
                self._compute(k, self.latest)
            else:
                self._hold(k * self.scn.ts_s)
            if k % HEARTBEAT_EVERY == 0:
                self.heartbeat()
            self.send(ClockAck(node=NodeId.VCU, tick=k))
            k += 1

    def run_realtime(self) -> None:
        # the first step's one-time costs before the clock runs; a controller that fails here
        # fails again in the run, where the node handles it (one that hangs fails here)
        self._warm_up()
        t0 = self.await_start(self.handle)
        dil, ts = self.scn.clock.factor, self.scn.ts_s
        self.state = NodeState.RUNNING
        k = 0
        self.start_beats(t0, dil)
        due: float | None = None  # virtual time by which the next sample must have come
        while not self.stop_event.is_set():
            rx = self.recv(0.005)
            now = (time.time() - t0) / dil
            if rx is not None:
                msg = rx.msg
                if isinstance(msg, ClockTick | ClockAck):
                    if self.is_stop(msg):
                        return
                else:
                    self.handle(rx)
            if self._new_state and self.latest is not None:
                self._new_state = False
                cpu0, wall0 = time.thread_time(), time.time()
                self._compute(k, self.latest, now_s=now)
                work = time.thread_time() - cpu0
                due_wall = t0 + (self.latest.t + ts) * dil
                seen = time.time()
                self.cost("work", work)
                self.cost("step_wall", seen - wall0)
                if seen > due_wall:
                    self.missed(
                        self.latest.t,
                        deadline=due_wall,
                        seen=seen,
                        budget_s=ts * dil,
                        work_cpu_s=work,
                        step="controller step",
                    )
                due = self.latest.t + 2.0 * ts
                k += 1
                if self.gc_every_s and time.monotonic() >= self._gc_due:
                    self.collect_garbage()  # right after a command: the next state is ~Ts away
            elif due is not None and now > due:
                self._hold(now)  # the sample did not come: hold, do not compute from stale data
                due += ts
                k += 1
            self.beat()

    def report_stats(self) -> dict[str, Any]:
        out = super().report_stats()
        out["state_holds"] = self.state_holds
        out["command_fallbacks"] = self.command_fallbacks
        out["state_frames_rejected"] = self.states.rejected
        ctl = self.core.controller
        if isinstance(ctl, GuardedController):
            out["controller_guard"] = ctl.report()
        return out

    def finish(self) -> None:
        self.watchdog.close()
        if self._file is not None:
            self._file.close()
            self._file = None
