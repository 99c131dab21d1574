"""The three bench roles as pure components with a step method, no CAN involved.

The in-process simulator wires them directly; the bench nodes (``hilbench.nodes``) wrap the
very same objects and only move their inputs and outputs over the bus.  Time is in seconds of
the scenario's clock (virtual in lockstep).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hilbench.control.base import ControlOutput
from hilbench.control.predictive import PredictiveController
from hilbench.delay.clock import SbwClock
from hilbench.delay.distributions import DelaySampler
from hilbench.delay.mailbox import SbwMailbox
from hilbench.delay.types import ArrivalReport, Command, DelayFeedback, Latch, LatchReport
from hilbench.vehicle.plant import VehiclePlant
from hilbench.vehicle.state import VehicleState

__all__ = ["GatewayCore", "LatchEvent", "SbwPlantCore", "VcuCore"]


class VcuCore:
    """The VCU: collects SBW feedback, runs the controller once per period, numbers commands."""

    def __init__(self, controller: PredictiveController) -> None:
        self.controller = controller
        self.seq = 0
        self._arrivals: list[ArrivalReport] = []
        self._latches: list[LatchReport] = []
        self.sent: dict[int, float] = {}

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
        reports given to :meth:`on_arrival` / :meth:`on_latch` are used.
        """
        if feedback is None:
            feedback = DelayFeedback(arrivals=tuple(self._arrivals), latches=tuple(self._latches))
            self._arrivals.clear()
            self._latches.clear()
        out = self.controller.step(state, feedback)
        sent = state.t if now_s is None else now_s
        cmd = Command(seq=self.seq, value=out.delta, sent_s=sent)
        self.seq += 1
        return cmd, out


class GatewayCore:
    """The gateway: draws one delay per command from the scenario's distribution."""

    def __init__(self, sampler: DelaySampler, rng: np.random.Generator) -> None:
        self._sampler = sampler
        self._rng = rng
        self.drawn: list[float] = []

    def on_command(self, cmd: Command) -> tuple[float, float]:
        """Return (release time, drawn delay) for ``cmd``."""
        # whole microseconds: the resolution of every stamp on the bus (GW_Diag carries it)
        d = round(float(self._sampler.draw(self._rng)) * 1e6) * 1e-6
        return cmd.sent_s + d, d


@dataclass(frozen=True, slots=True)
class LatchEvent:
    """One SBW cycle start: the latch, and the reports the SBW sends back about it."""

    latch: Latch
    report: LatchReport
    arrivals: tuple[ArrivalReport, ...] = field(default=())


class SbwPlantCore:
    """The SBW node and the vehicle: mailbox latched at cycle starts, plant in between.

    Time advances in whole plant steps (``dt``); cycle starts come from the SBW clock.
    """

    def __init__(
        self, plant: VehiclePlant, mailbox: SbwMailbox, clock: SbwClock, *, dt: float
    ) -> None:
        self.plant = plant
        self.mailbox = mailbox
        self.clock = clock
        self.dt = dt
        self.target = 0.0
        self._arrived: dict[int, float] = {}
        self.t = 0.0

    @property
    def state(self) -> VehicleState:
        return self.plant.state

    def receive(self, cmd: Command, arrived_s: float) -> None:
        """A command frame reached the mailbox at ``arrived_s``."""
        self._arrived[cmd.seq] = arrived_s
        self.mailbox.offer(cmd, arrived_s)

    def integrate_to(self, until: float) -> None:
        """Integrate the plant up to ``until`` holding the latched target (no latching)."""
        n = round((until - self.t) / self.dt)
        if n > 0:
            self.plant.advance(self.target, n * self.dt)
        self.t = until

    def latch_now(self) -> LatchEvent:
        """Latch the mailbox at the current time (which must be an SBW cycle start)."""
        s = self.t
        latch: Latch = self.mailbox.latch(s)
        cmd = latch.applied
        if cmd is not None:
            self.target = cmd.value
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
        return LatchEvent(latch=latch, report=report, arrivals=arrivals)

    def advance(self, t_next: float) -> list[LatchEvent]:
        """Run every SBW cycle start in [t, t_next) and integrate the plant up to ``t_next``."""
        events: list[LatchEvent] = []
        for s in self.clock.starts_in(self.t, t_next):
            self.integrate_to(s)
            events.append(self.latch_now())
        self.integrate_to(t_next)
        return events
