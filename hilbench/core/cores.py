"""The three bench roles as pure components with a step method, no CAN involved.

The in-process simulator wires them directly; the bench nodes (``hilbench.nodes``) wrap the
very same objects and only move their inputs and outputs over the bus.  Time is in seconds of
the scenario's clock (virtual in lockstep).  The fault behaviour (gateway injection, SBW
E2E checks, timeout and safe reaction, VCU fallbacks) lives here too, so the simulation and
the bench behave identically (docs/faults.md).
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from hilbench.bus.e2e import COUNTER_MODULO, CounterGuard, E2EVerdict
from hilbench.bus.messages import GwFault, SafeReaction
from hilbench.control.base import Controller, ControlOutput
from hilbench.delay.clock import TIME_TOL_S, SbwClock
from hilbench.delay.distributions import DelaySampler
from hilbench.delay.mailbox import SbwMailbox
from hilbench.delay.types import ArrivalReport, Command, DelayFeedback, Latch, LatchReport
from hilbench.faults.inject import CopyPlan, FaultInjector
from hilbench.plant.base import Plant
from hilbench.vehicle.state import VehicleState

__all__ = [
    "TARGET_ANGLE_LIMIT_RAD",
    "Forward",
    "ForwardQueue",
    "GatewayCore",
    "GatewayDecision",
    "LatchEvent",
    "SbwPlantCore",
    "VcuCore",
    "sendable",
]

#: The TargetAngle range of the DBC (rad): the encoder refuses anything outside, and NaN.
TARGET_ANGLE_LIMIT_RAD = 1.0


def sendable(value: float) -> bool:
    """True if a target angle can go on the bus (finite, within +-1 rad)."""
    return math.isfinite(value) and abs(value) <= TARGET_ANGLE_LIMIT_RAD


class VcuCore:
    """The VCU: collects SBW feedback, runs the controller once per period, numbers commands.

    Fallbacks (counted): :meth:`fallback` turns a command the bus cannot carry into one it
    can (a finite out-of-range angle is clipped to +-1 rad, NaN/inf holds the last command
    sent); :meth:`hold` sends the last command again when there is no fresh state to
    compute from.
    """

    def __init__(self, controller: Controller) -> None:
        self.controller = controller
        self.seq = 0
        self._arrivals: list[ArrivalReport] = []
        self._latches: list[LatchReport] = []
        self.sent: dict[int, float] = {}
        self.last_value = 0.0
        self.fallbacks = 0
        self.holds = 0

    def on_arrival(self, report: ArrivalReport) -> None:
        self._arrivals.append(report)

    def on_latch(self, report: LatchReport) -> None:
        self._latches.append(report)

    def step(
        self,
        state: VehicleState,
        feedback: DelayFeedback | None = None,
        *,
        now_s: float | None = None,
    ) -> tuple[Command, ControlOutput]:
        """Compute and number the command to send at ``now_s`` (default: the state's stamp).

        ``feedback`` is what the bus delivered since the previous step; without it, the
        reports given to :meth:`on_arrival` / :meth:`on_latch` are used.  The command is the
        controller's output as is (check it with :func:`sendable`).
        """
        if feedback is None:
            feedback = DelayFeedback(arrivals=tuple(self._arrivals), latches=tuple(self._latches))
            self._arrivals.clear()
            self._latches.clear()
        out = self.controller.step(state, feedback)
        sent = state.t if now_s is None else now_s
        cmd = Command(seq=self.seq, value=out.delta, sent_s=sent)
        self.seq += 1
        if sendable(cmd.value):
            self.last_value = cmd.value
        return cmd, out

    def fallback(self, cmd: Command) -> Command:
        """``cmd`` made sendable: clipped to +-1 rad if finite, else the last value (counted)."""
        v = cmd.value
        if math.isfinite(v):
            v = max(-TARGET_ANGLE_LIMIT_RAD, min(TARGET_ANGLE_LIMIT_RAD, v))
        else:
            v = self.last_value
        self.fallbacks += 1
        self.last_value = v
        return replace(cmd, value=v)

    def hold(self, now_s: float) -> Command:
        """A new command repeating the last value, sent at ``now_s`` (counted)."""
        cmd = Command(seq=self.seq, value=self.last_value, sent_s=now_s)
        self.seq += 1
        self.holds += 1
        return cmd


@dataclass(frozen=True, slots=True)
class Forward:
    """One frame due at the SBW: the command, its release time, its bit flips, its order."""

    cmd: Command
    release_s: float
    order: int
    plan: CopyPlan = field(default=CopyPlan())

    @property
    def corrupted(self) -> bool:
        return self.plan.corrupted


class ForwardQueue:
    """Forwards waiting for their release time, ties in the order queued (the gateway's store
    and forward; also :class:`hilbench.core.timed.DrawnGateway`)."""

    def __init__(self) -> None:
        self._queue: list[tuple[float, int, Forward]] = []
        self._order = 0

    def push(self, cmd: Command, release_s: float, plan: CopyPlan | None = None) -> Forward:
        """Queue ``cmd`` for ``release_s``; the forward queued."""
        fwd = Forward(
            cmd=cmd,
            release_s=release_s,
            order=self._order,
            plan=CopyPlan() if plan is None else plan,
        )
        heapq.heappush(self._queue, (release_s, self._order, fwd))
        self._order += 1
        return fwd

    def next_release(self) -> float | None:
        """Release time of the next queued frame (None: queue empty)."""
        return self._queue[0][0] if self._queue else None

    def release_before(self, t: float) -> list[Forward]:
        """Pop every queued frame released before ``t`` (minus the time tolerance), in order."""
        out = []
        while self._queue and self._queue[0][0] < t - TIME_TOL_S:
            out.append(heapq.heappop(self._queue)[2])
        return out

    def pop_due(self) -> Forward:
        """Pop the next queued frame (realtime: its release time has come)."""
        return heapq.heappop(self._queue)[2]


@dataclass(frozen=True, slots=True)
class GatewayDecision:
    """What the gateway did with one command: the delay applied and the faults injected."""

    cmd: Command
    release_s: float
    delay_s: float
    faults: tuple[GwFault, ...]
    forwards: tuple[Forward, ...]


class GatewayCore:
    """The gateway: one delay per command from the scenario's distribution, faults injected,
    and the release queue (frames leave in release order, ties in arrival order)."""

    def __init__(
        self,
        sampler: DelaySampler,
        rng: np.random.Generator,
        injector: FaultInjector | None = None,
    ) -> None:
        self._sampler = sampler
        self._rng = rng
        self.injector = injector
        self.drawn: list[float] = []
        self._forwards = ForwardQueue()

    @property
    def injected(self) -> dict[str, int]:
        """Faults injected so far, by kind (empty without an injector)."""
        return dict(self.injector.injected) if self.injector is not None else {}

    def _draw(self) -> float:
        # whole microseconds: the resolution of every stamp on the bus (GW_Diag carries it)
        return round(float(self._sampler.draw(self._rng)) * 1e6) * 1e-6

    def on_command(self, cmd: Command) -> tuple[float, float]:
        """(release time, drawn delay) of ``cmd``: the delay alone, no faults, no queue."""
        d = self._draw()
        return cmd.sent_s + d, d

    def decide(self, cmd: Command, received_s: float | None = None) -> GatewayDecision:
        """Draw the delay and the faults of ``cmd`` and queue its copies for release.

        ``received_s``: when the frame reached the gateway (store and forward: the delay runs
        from there); None, the bus has no timing of its own: the VCU's send stamp.
        """
        d = self._draw()
        start = cmd.sent_s if received_s is None else received_s
        if self.injector is None:
            faults: tuple[GwFault, ...] = ()
            copies: tuple[CopyPlan, ...] = (CopyPlan(),)
        else:
            plan = self.injector.plan(start, d)
            d, faults, copies = plan.delay_s, plan.faults, plan.copies
        release = start + d
        forwards = tuple(self._forwards.push(cmd, release, c) for c in copies)
        return GatewayDecision(cmd, release, d, faults, forwards)

    def next_release(self) -> float | None:
        """Release time of the next queued frame (None: queue empty)."""
        return self._forwards.next_release()

    def release_before(self, t: float) -> list[Forward]:
        """Pop every queued frame released before ``t`` (minus the time tolerance), in order."""
        return self._forwards.release_before(t)

    def pop_due(self) -> Forward:
        """Pop the next queued frame (realtime: its release time has come)."""
        return self._forwards.pop_due()


@dataclass(frozen=True, slots=True)
class LatchEvent:
    """One SBW cycle start: the latch, the reports the SBW sends back about it, and the E2E
    flags and safe-reaction state of the cycle."""

    latch: Latch
    report: LatchReport
    arrivals: tuple[ArrivalReport, ...] = field(default=())
    crc_fault: bool = False
    counter_fault: bool = False
    reaction: SafeReaction = SafeReaction.NONE


SafeReactionName = Literal["hold", "ramp-to-zero"]
_REACTIONS: dict[str, SafeReaction] = {
    "hold": SafeReaction.HOLD,
    "ramp-to-zero": SafeReaction.RAMP_TO_ZERO,
}


class SbwPlantCore:
    """The SBW node and the vehicle: mailbox latched at cycle starts, plant in between.

    Time advances in whole plant steps (``dt``); cycle starts come from the SBW clock.  The
    plant is any :class:`~hilbench.plant.Plant` kind (``plant.kind``), stepped the same way.

    E2E (docs/faults.md): :meth:`receive` rejects a frame with a bad CRC and, when given its
    alive counter, one whose counter the guard refuses (a repeat, or a jump outside
    ``counter_window``); both are counted and flagged in the next latch report.  A cycle
    start at which no valid frame was taken is a miss; after min(``timeout_cycles``,
    16 - 2 W) misses the guard forgets its counter history (a longer gap would make a 4-bit
    counter look repeated or late), and ``timeout_cycles`` misses in a row start the
    ``safe_reaction`` (``hold``: keep the last valid command; ``ramp-to-zero``:
    target 0, reached at the actuator's rate limit), counted in ``safe_reactions``; the
    next valid frame ends it.
    """

    def __init__(
        self,
        plant: Plant,
        mailbox: SbwMailbox,
        clock: SbwClock,
        *,
        dt: float,
        counter_window: int = COUNTER_MODULO // 2 - 1,
        timeout_cycles: int = 10,
        safe_reaction: SafeReactionName = "hold",
    ) -> None:
        self.plant = plant
        self.mailbox = mailbox
        self.clock = clock
        self.dt = dt
        self.target = 0.0
        self._arrived: dict[int, float] = {}
        self.t = 0.0
        self.guard = CounterGuard(counter_window, counter_window)
        self.timeout_cycles = timeout_cycles
        # a gap of 16 - W frames or more looks like a repeat or a late frame to a 4-bit
        # counter: the guard forgets its history before that (and at the timeout)
        self.guard_reset_cycles = max(1, min(timeout_cycles, COUNTER_MODULO - 2 * counter_window))
        self.safe_kind = _REACTIONS[safe_reaction]
        self.reaction = SafeReaction.NONE
        self.rejected_crc = 0
        self.rejected_counter = 0
        self.safe_reactions = 0
        self._misses = 0
        self._crc_fault = False
        self._counter_fault = False

    @property
    def state(self) -> VehicleState:
        return self.plant.state

    def fault_state(self) -> tuple[int, int, int, SafeReaction]:
        """(rejected CRC, rejected counter, safe-reaction entries, current reaction)."""
        return (self.rejected_crc, self.rejected_counter, self.safe_reactions, self.reaction)

    def receive(
        self, cmd: Command, arrived_s: float, *, alive: int | None = None, crc_ok: bool = True
    ) -> E2EVerdict:
        """A command frame reached the SBW at ``arrived_s``: check it, offer it if valid.

        ``alive`` is the frame's alive counter (None: no counter check); ``crc_ok`` its CRC
        verdict.  Returns the E2E verdict (accepted ones went into the mailbox).
        """
        if not crc_ok:
            self.rejected_crc += 1
            self._crc_fault = True
            return E2EVerdict.BAD_CRC
        verdict = E2EVerdict.OK
        if alive is not None:
            verdict = self.guard.judge(alive, True)
            if not verdict.accepted:
                self.rejected_counter += 1
                self._counter_fault = True
                return verdict
        self._arrived[cmd.seq] = arrived_s
        self.mailbox.offer(cmd, arrived_s)
        return verdict

    def integrate_to(self, until: float) -> None:
        """Integrate the plant up to ``until`` holding the latched target (no latching)."""
        n = round((until - self.t) / self.dt)
        if n > 0:
            self.plant.advance(self.target, n * self.dt)
        self.t = until

    def _supervise(self, latch: Latch) -> None:
        """Count misses, enter or leave the safe reaction, set the target."""
        if latch.fresh or latch.overwritten:
            self._misses = 0
            self.reaction = SafeReaction.NONE
        else:
            self._misses += 1
            if self._misses == self.guard_reset_cycles:
                self.guard.reset()
            if self._misses >= self.timeout_cycles and self.reaction is SafeReaction.NONE:
                self.reaction = self.safe_kind
                self.safe_reactions += 1
        cmd = latch.applied
        if self.reaction is SafeReaction.RAMP_TO_ZERO:
            self.target = 0.0
        elif cmd is not None:
            self.target = cmd.value

    def latch_now(self) -> LatchEvent:
        """Latch the mailbox at the current time (which must be an SBW cycle start)."""
        s = self.t
        latch: Latch = self.mailbox.latch(s)
        self._supervise(latch)
        cmd = latch.applied
        taken = ([cmd] if (cmd is not None and latch.fresh) else []) + list(latch.overwritten)
        taken.sort(key=lambda c: self._arrived.get(c.seq, s))
        arrivals = tuple(
            ArrivalReport(seq=c.seq, sent_s=c.sent_s, arrived_s=self._arrived.pop(c.seq, s))
            for c in taken
        )
        report = LatchReport(
            latched_s=s,
            seq=None if cmd is None else cmd.seq,
            sent_s=None if cmd is None else cmd.sent_s,
            arrived_s=latch.arrived_s,
        )
        event = LatchEvent(
            latch=latch,
            report=report,
            arrivals=arrivals,
            crc_fault=self._crc_fault,
            counter_fault=self._counter_fault,
            reaction=self.reaction,
        )
        self._crc_fault = self._counter_fault = False
        return event

    def advance(self, t_next: float) -> list[LatchEvent]:
        """Run every SBW cycle start in [t, t_next) and integrate the plant up to ``t_next``."""
        events: list[LatchEvent] = []
        for s in self.clock.starts_in(self.t, t_next):
            self.integrate_to(s)
            events.append(self.latch_now())
        self.integrate_to(t_next)
        return events
