"""One bench period on a bus with timing of its own (docs/network.md, "The bench on the bus").

:class:`TimedBench` moves the three cores' frames over a :class:`BenchNetwork` instead of
handing them over at once: the gateway acts when VCU_TargetAngle reaches it and releases the
forward from its own queue when the injected delay has elapsed (store and forward); the SBW
offers SBW_TargetAngle to its mailbox at its delivery time and still latches only at its cycle
starts (the rule is unchanged); the VCU learns arrivals and latches when SBW_Arrival and
SBW_StatusMailbox reach it.  So the mailbox sees arrival = send + network + injected delay +
network, and the delay the VCU recovers (arrival or latch minus its send stamp) is the total.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Protocol

from hilbench.bus.codec import Codec
from hilbench.bus.e2e import COUNTER_MODULO
from hilbench.bus.messages import GwFault
from hilbench.core.cores import Forward, ForwardQueue, LatchEvent, SbwPlantCore
from hilbench.core.network import (
    HEARTBEAT_EVERY,
    STATE_FRAMES,
    BenchNetwork,
    bench_frames,
)
from hilbench.core.seeds import stream
from hilbench.delay.clock import TIME_TOL_S
from hilbench.delay.types import ArrivalReport, Command, LatchReport
from hilbench.faults.inject import FaultInjector
from hilbench.network.medium import BusMedium, Delivery
from hilbench.network.plan import network_plan
from hilbench.network.types import RestbusSource
from hilbench.scenario import Scenario

__all__ = ["DrawnGateway", "PlantTimedBench", "TimedBench", "build_network"]


def build_network(
    scn: Scenario,
    codec: Codec,
    restbus: Sequence[RestbusSource] = (),
    *,
    base_dir: Path | None = None,
) -> BenchNetwork | None:
    """The scenario's timed bus (None when ``bus.timing`` is off): the medium at the bit rates
    :func:`~hilbench.network.plan.network_plan` resolves (``base_dir``: the scenario's
    directory), its bit errors drawn from the seeded stream ``network``, the bench's frames
    from the codec's DBC, and the restbus sources given."""
    timing = scn.bus.timing
    plan = network_plan(scn, base_dir)
    if timing is None or plan is None:
        return None
    medium = BusMedium(
        float(plan.bitrate),
        float(plan.data_bitrate),
        bit_error_rate=timing.bit_error_rate,
        rng=stream(scn.seed, "network"),
    )
    return BenchNetwork(medium, bench_frames(codec.database), restbus)


class ReportSink(Protocol):
    """Who reads the SBW's reports as the bus delivers them (the VCU core)."""

    def on_arrival(self, report: ArrivalReport) -> None: ...

    def on_latch(self, report: LatchReport) -> None: ...


class _Decision(Protocol):
    @property
    def delay_s(self) -> float: ...

    @property
    def faults(self) -> tuple[GwFault, ...]: ...


class TimedGateway(Protocol):
    """The gateway as the timed bus drives it (:class:`~hilbench.core.cores.GatewayCore`,
    or :class:`DrawnGateway` in the plant node)."""

    def decide(self, cmd: Command, received_s: float | None = None) -> _Decision | None: ...

    def next_release(self) -> float | None: ...

    def release_before(self, t: float) -> list[Forward]: ...


class TimedBench:
    """The period of the simulation with the bench's frames on the timed bus."""

    def __init__(
        self, net: BenchNetwork, vcu: ReportSink, gateway: TimedGateway, sbw: SbwPlantCore
    ) -> None:
        self.net = net
        self.vcu = vcu
        self.gw = gateway
        self.sbw = sbw
        self._drawn: dict[int, float] = {}
        net.on("VCU_TargetAngle", self._at_gateway)
        net.on("SBW_TargetAngle", self._at_sbw)
        net.on("SBW_Arrival", self._arrival)
        net.on("SBW_StatusMailbox", self._latch)

    # -- receivers ------------------------------------------------------------------------------

    def _at_gateway(self, d: Delivery, payload: object) -> None:
        if not isinstance(payload, Command):
            return
        now = d.t_delivered
        decision = self.gw.decide(payload, received_s=now)
        if decision is None:  # a gateway that refused the command: nothing sent for it
            return
        self._drawn[payload.seq] = decision.delay_s
        # a forward due at once goes before the diagnostic (forwarding is the gateway's job)
        for fwd in self.gw.release_before(now + 2 * TIME_TOL_S):
            self.net.send("SBW_TargetAngle", fwd.release_s, fwd)
        for _ in decision.faults or (GwFault.NONE,):  # the gateway's: one per fault
            self.net.send("GW_Diag", now)
        if payload.seq % HEARTBEAT_EVERY == 0:
            self.net.send("HB_GW", now)

    def _at_sbw(self, d: Delivery, payload: object) -> None:
        if isinstance(payload, Forward):
            self.sbw.receive(
                payload.cmd,
                d.t_delivered,
                alive=payload.cmd.seq % COUNTER_MODULO,
                crc_ok=not payload.corrupted,
            )

    def _arrival(self, d: Delivery, payload: object) -> None:
        if isinstance(payload, ArrivalReport):
            self.vcu.on_arrival(payload)

    def _latch(self, d: Delivery, payload: object) -> None:
        if isinstance(payload, LatchEvent):
            self.vcu.on_latch(payload.report)

    def take_drawn(self, seq: int) -> float | None:
        """The delay the gateway drew for command ``seq`` if it has reached the gateway
        (None: not yet, then it is never recorded; older ones are forgotten: bounded)."""
        drawn = self._drawn.pop(seq, None)
        if len(self._drawn) > 64:
            for old in [s for s in self._drawn if s < seq]:
                del self._drawn[old]
        return drawn

    # -- the period -----------------------------------------------------------------------------

    def pump(self, until: float) -> None:
        """Run the bus to ``until``: deliveries and the gateway's releases in time order."""
        self.net.pump(until, self.gw.next_release, self._release)

    def _release(self, t: float) -> None:
        for fwd in self.gw.release_before(t + 2 * TIME_TOL_S):
            self.net.send("SBW_TargetAngle", fwd.release_s, fwd)

    def begin(self, k: int, t0: float, t1: float) -> None:
        """Period k, [t0, t1), starts: the restbus up to t1 is offered, the plant's
        (heartbeat and) state frames of t0 queued."""
        self.net.offer_until(t1)
        self.pump(t0)
        if k % HEARTBEAT_EVERY == 0:
            self.net.send("HB_SBW", t0)
        for name in STATE_FRAMES:
            self.net.send(name, t0)

    def command(self, k: int, cmd: Command, t: float) -> None:
        """The VCU queues its command of period k at ``t`` (then its heartbeat)."""
        self.net.send("VCU_TargetAngle", t, cmd)
        if k % HEARTBEAT_EVERY == 0:
            self.net.send("HB_VCU", t)

    def advance(self, t1: float) -> list[LatchEvent]:
        """Every SBW cycle start before ``t1`` (the bus run up to each first), the plant
        integrated to ``t1``; the SBW's reports of each latch are queued at its start."""
        sbw, net = self.sbw, self.net
        events: list[LatchEvent] = []
        for s in sbw.clock.starts_in(sbw.t, t1):
            self.pump(s)
            sbw.integrate_to(s)
            ev = sbw.latch_now()
            events.append(ev)
            for a in ev.arrivals:
                net.send("SBW_Arrival", s, a)
            net.send("SBW_Status", s)
            net.send("SBW_StatusEcho", s)
            net.send("SBW_StatusMailbox", s, ev)
        self.pump(t1)
        sbw.integrate_to(t1)
        return events


#: GW_Diag and VCU_TargetAngle carry the command's seq modulo this (hilbench.bus.messages).
_WIRE_SEQ = 1 << 16


class DrawnGateway(ForwardQueue):
    """The gateway as the plant node's timed bus sees it (lockstep, docs/network.md): the
    delay each command gets is the one the gateway node drew and announced in its GW_Diag
    (:meth:`drawn`), and it runs from the command's arrival at the gateway, as the medium
    delivers it (store and forward, as :class:`~hilbench.core.cores.GatewayCore` with a
    ``received_s``).  A command the gateway refused (no GW_Diag) is not forwarded.

    With the scenario's faults, ``injector`` is a copy of the gateway's (the same stream
    ``faults``, drawn in the same order: the commands the gateway planned, in the order they
    reach it), planned at the medium's arrival as the simulation's gateway plans them: the
    same drops, duplicates, corrupted copies and reorder extras as the gateway node's, which
    announced them in its GW_Diag (the draw less the reorder extra is the delay planned on).
    Outage windows are judged at the release time, which differs between the two, so the
    launcher refuses them beside the timed bus in lockstep."""

    def __init__(self, injector: FaultInjector | None = None) -> None:
        super().__init__()
        self._draws: dict[int, tuple[float, bool]] = {}
        self.injector = injector

    def drawn(self, wire_seq: int, delay_s: float, fault: GwFault = GwFault.NONE) -> None:
        """The gateway announced ``delay_s`` (and ``fault``: one GW_Diag per fault) for the
        command of wire seq ``wire_seq``."""
        key = wire_seq % _WIRE_SEQ
        prev = self._draws.get(key)
        extra = fault is GwFault.EXTRA_DELAY or (prev is not None and prev[1])
        self._draws[key] = (delay_s, extra)
        if len(self._draws) > 4096:  # bounded: draws whose command never came are dropped
            for old in list(self._draws)[:2048]:
                del self._draws[old]

    def decide(self, cmd: Command, received_s: float | None = None) -> _Drawn | None:
        drawn = self._draws.pop(cmd.seq % _WIRE_SEQ, None)
        if drawn is None:
            return None
        d, extra = drawn
        start = cmd.sent_s if received_s is None else received_s
        if self.injector is None:
            self.push(cmd, start + d)
            return _Drawn(d, ())
        reorder = self.injector.config.reorder
        base = d - reorder.extra_delay_s if extra and reorder is not None else d
        plan = self.injector.plan(start, round(base * 1e6) * 1e-6)
        for copy in plan.copies:
            self.push(cmd, start + plan.delay_s, copy)
        return _Drawn(plan.delay_s, plan.faults)


class _Drawn:
    __slots__ = ("delay_s", "faults")

    def __init__(self, delay_s: float, faults: tuple[GwFault, ...]) -> None:
        self.delay_s = delay_s
        self.faults = faults


class _Outbox:
    """The SBW's reports in the order the bus delivers them to the VCU."""

    def __init__(self) -> None:
        self.items: list[ArrivalReport | LatchEvent] = []

    def on_arrival(self, report: ArrivalReport) -> None:
        self.items.append(report)

    def on_latch(self, report: LatchReport) -> None:  # pragma: no cover - _latch overrides
        raise AssertionError("the plant's timed bus hands over the whole latch event")


class PlantTimedBench(TimedBench):
    """The timed bus run by the plant node in a lockstep bench (docs/network.md, "The
    lockstep bench on the timed bus").

    The plant node is the clock master and has the last turn of each period, so it is the
    one node that knows, by then, every frame of the period: its own, the VCU's command (read
    off the bus) and the gateway's draw (its GW_Diag).  It runs the simulation's
    :class:`TimedBench` on them with the real SBW core, the gateway's draws
    (:class:`DrawnGateway`) and, in place of the VCU core, an outbox: the SBW's reports
    leave the plant node, onto the host bus, only once the medium has delivered them
    (:meth:`take_reports`), so the VCU reads each one at the first sample time after its
    delivery, as the simulation's VCU does.
    """

    def __init__(
        self, net: BenchNetwork, sbw: SbwPlantCore, injector: FaultInjector | None = None
    ) -> None:
        self._outbox = _Outbox()
        self.drawn_gateway = DrawnGateway(injector)
        super().__init__(net, self._outbox, self.drawn_gateway, sbw)

    def _latch(self, d: Delivery, payload: object) -> None:
        if isinstance(payload, LatchEvent):
            self._outbox.items.append(payload)

    def take_reports(self) -> list[ArrivalReport | LatchEvent]:
        """The reports the medium delivered since the last call, in delivery order."""
        out = self._outbox.items
        self._outbox.items = []
        return out
