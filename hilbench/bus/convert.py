"""Bus messages <-> the value types of the bench (``VehicleState``, ``hilbench.delay.types``).

Sending side: plain functions that build the messages (wire wrapping is done by the codec).
Receiving side: small assemblers that put multi-frame records back together and unwrap
stamps and sequence numbers against a running reference (the newest value seen), which is
valid as long as consecutive records are less than half a wrap period apart (35.8 min for
stamps, 32768 for sequence numbers).

Assemblers ignore frames whose ``e2e`` verdict has a bad CRC (counted in ``rejected``);
a counter jump is not a reason to discard data that passed its CRC.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

from hilbench.bus.messages import (
    BusMessage,
    E2EMessage,
    SbwArrival,
    SbwStatus,
    SbwStatusEcho,
    SbwStatusMailbox,
    TargetAngle,
    VcuTargetAngle,
    VehHeading,
    VehPosition,
    VehStamp,
    VehSteering,
    VehVelocity,
)
from hilbench.bus.wrap import SEQ_BITS, unwrap_s, unwrap_seq
from hilbench.delay.types import ArrivalReport, Command, DelayFeedback, Latch, LatchReport
from hilbench.vehicle.state import VehicleState

__all__ = [
    "FeedbackAssembler",
    "StateAssembler",
    "StateFrames",
    "arrival_to_message",
    "command_to_message",
    "latch_to_messages",
    "message_to_command",
    "quantise_us",
    "state_to_messages",
]

StateFrames = tuple[VehStamp, VehPosition, VehHeading, VehVelocity, VehSteering]
_STATE_KINDS = (VehStamp, VehPosition, VehHeading, VehVelocity, VehSteering)
_SAMPLE_BITS = 8


def quantise_us(t_s: float) -> float:
    """``t_s`` rounded to the microsecond, as the wire carries it (s)."""
    return round(t_s * 1e6) * 1e-6


def _crc_bad(msg: BusMessage) -> bool:
    return isinstance(msg, E2EMessage) and msg.e2e is not None and not msg.e2e.crc_ok


# --- commands -------------------------------------------------------------------------------


def command_to_message(cmd: Command) -> VcuTargetAngle:
    """The VCU_TargetAngle of a command (seq and stamp wrap in the codec)."""
    return VcuTargetAngle(seq=cmd.seq, angle=cmd.value, sent_s=cmd.sent_s)


def message_to_command(msg: TargetAngle, *, seq_reference: int, time_reference_s: float) -> Command:
    """A received target angle as a ``Command``, seq and send stamp unwrapped near the refs."""
    return Command(
        seq=unwrap_seq(msg.seq, seq_reference),
        value=msg.angle,
        sent_s=unwrap_s(msg.sent_s, time_reference_s),
    )


# --- vehicle state --------------------------------------------------------------------------


def state_to_messages(state: VehicleState, counter: int) -> StateFrames:
    """The five VEH_* frames of one state sample, tied by ``counter`` (wraps at 256).

    The axle slip angles and forces of ``VehicleState`` are not on the bus.
    """
    return (
        VehStamp(counter, state.t, state.ay),
        VehPosition(counter, state.x, state.y),
        VehHeading(counter, state.psi, state.r),
        VehVelocity(counter, state.vx, state.vy),
        VehSteering(counter, state.delta, state.delta_rate),
    )


@dataclass(slots=True)
class _PendingSample:
    stamp: VehStamp | None = None
    pos: VehPosition | None = None
    head: VehHeading | None = None
    vel: VehVelocity | None = None
    steer: VehSteering | None = None

    def put(self, msg: BusMessage) -> None:
        if isinstance(msg, VehStamp):
            self.stamp = msg
        elif isinstance(msg, VehPosition):
            self.pos = msg
        elif isinstance(msg, VehHeading):
            self.head = msg
        elif isinstance(msg, VehVelocity):
            self.vel = msg
        elif isinstance(msg, VehSteering):
            self.steer = msg


class StateAssembler:
    """Collects VEH_* frames; returns the ``VehicleState`` once a sample is complete.

    A sample is complete when all five frames with one sample counter have arrived, in any
    order.  At most ``max_pending`` incomplete samples are kept (oldest dropped, counted in
    ``dropped``), so memory stays bounded.  The sample time is unwrapped near the previous
    sample's time (initially ``reference_s``).
    """

    def __init__(self, reference_s: float = 0.0, max_pending: int = 4) -> None:
        self._reference_s = reference_s
        self._max_pending = max(1, max_pending)
        self._pending: OrderedDict[int, _PendingSample] = OrderedDict()
        self.dropped = 0

    def add(self, msg: BusMessage) -> VehicleState | None:
        """Feed one decoded message (others than VEH_* are ignored)."""
        if not isinstance(msg, _STATE_KINDS):
            return None
        key = msg.counter % (1 << _SAMPLE_BITS)
        p = self._pending.setdefault(key, _PendingSample())
        p.put(msg)
        stamp, pos, head, vel, steer = p.stamp, p.pos, p.head, p.vel, p.steer
        if stamp is None or pos is None or head is None or vel is None or steer is None:
            while len(self._pending) > self._max_pending:
                self._pending.popitem(last=False)
                self.dropped += 1
            return None
        del self._pending[key]
        t = unwrap_s(stamp.t_s, self._reference_s)
        self._reference_s = t
        return VehicleState(
            t=t,
            x=pos.x,
            y=pos.y,
            psi=head.psi,
            vx=vel.vx,
            vy=vel.vy,
            r=head.r,
            delta=steer.delta,
            delta_rate=steer.delta_rate,
            ay=stamp.ay,
        )


# --- SBW feedback ---------------------------------------------------------------------------


def latch_to_messages(
    latch: Latch, *, crc_fault: bool = False, counter_fault: bool = False
) -> tuple[SbwStatus, SbwStatusEcho, SbwStatusMailbox]:
    """The three per-cycle SBW status frames of one latch (send them back to back).

    With no command applied yet, seq and stamps are 0 and ``no_command`` is set.  The count
    of overwritten frames saturates at 15 on the wire.
    """
    cmd = latch.applied
    seq = 0 if cmd is None else cmd.seq
    return (
        SbwStatus(
            latched_s=latch.at_s,
            seq=seq,
            no_command=cmd is None,
            fresh=latch.fresh,
            crc_fault=crc_fault,
            counter_fault=counter_fault,
        ),
        SbwStatusEcho(seq=seq, sent_s=0.0 if cmd is None else cmd.sent_s),
        SbwStatusMailbox(
            seq=seq, arrived_s=latch.arrived_s or 0.0, overwritten=len(latch.overwritten)
        ),
    )


def arrival_to_message(report: ArrivalReport) -> SbwArrival:
    """The SBW_Arrival frame of one received command (its send stamp is not on the wire)."""
    return SbwArrival(seq=report.seq, arrived_s=report.arrived_s)


@dataclass(slots=True)
class _PendingLatch:
    status: SbwStatus | None = None
    echo: SbwStatusEcho | None = None
    mailbox: SbwStatusMailbox | None = None


class FeedbackAssembler:
    """VCU side: turns SBW_Status* and SBW_Arrival frames into ``DelayFeedback``.

    Call :meth:`note_sent` for every command the VCU sends (the arrival frame carries no send
    stamp; it is looked up by seq among the last ``history`` commands), :meth:`add` for every
    decoded frame, and :meth:`take` once per controller step.  A latch report is complete when
    its three frames with the same alive counter and applied seq have arrived.
    """

    def __init__(self, reference_s: float = 0.0, history: int = 4096) -> None:
        self._ref_s = reference_s
        self._ref_seq = 0
        self._history = max(1, history)
        self._sent: OrderedDict[int, float] = OrderedDict()
        self._pending: OrderedDict[int, _PendingLatch] = OrderedDict()
        self._arrivals: list[ArrivalReport] = []
        self._latches: list[LatchReport] = []
        self.rejected = 0
        self.unmatched = 0

    def note_sent(self, cmd: Command) -> None:
        """Remember a command this VCU sent (its stamp as the wire carries it)."""
        self._sent[cmd.seq] = quantise_us(cmd.sent_s)
        self._sent.move_to_end(cmd.seq)
        while len(self._sent) > self._history:
            self._sent.popitem(last=False)
        self._ref_seq = cmd.seq
        self._ref_s = max(self._ref_s, cmd.sent_s)

    def add(self, msg: BusMessage) -> bool:
        """Feed one decoded message; True if it was a feedback frame (used or rejected)."""
        if not isinstance(msg, SbwArrival | SbwStatus | SbwStatusEcho | SbwStatusMailbox):
            return False
        if _crc_bad(msg):
            self.rejected += 1
            return True
        if isinstance(msg, SbwArrival):
            self._add_arrival(msg)
            return True
        key = msg.alive if msg.alive is not None else -1
        pending = self._pending.setdefault(key, _PendingLatch())
        if isinstance(msg, SbwStatus):
            pending.status = msg
        elif isinstance(msg, SbwStatusEcho):
            pending.echo = msg
        else:
            pending.mailbox = msg
        self._complete(key, pending)
        while len(self._pending) > 8:
            self._pending.popitem(last=False)
            self.unmatched += 1
        return True

    def take(self) -> DelayFeedback:
        """Everything completed since the previous call (then forgotten)."""
        out = DelayFeedback(arrivals=tuple(self._arrivals), latches=tuple(self._latches))
        self._arrivals.clear()
        self._latches.clear()
        return out

    def _seq(self, wire_seq: int) -> int:
        return unwrap_seq(wire_seq, self._ref_seq, SEQ_BITS)

    def _add_arrival(self, msg: SbwArrival) -> None:
        seq = self._seq(msg.seq)
        sent = self._sent.get(seq)
        if sent is None:
            self.unmatched += 1
            return
        arrived = unwrap_s(msg.arrived_s, sent)
        self._ref_s = max(self._ref_s, arrived)
        self._arrivals.append(ArrivalReport(seq=seq, sent_s=sent, arrived_s=arrived))

    def _complete(self, key: int, p: _PendingLatch) -> None:
        s, e, m = p.status, p.echo, p.mailbox
        if s is None or e is None or m is None:
            return
        del self._pending[key]
        if not s.seq == e.seq == m.seq:
            self.unmatched += 1
            return
        latched = unwrap_s(s.latched_s, self._ref_s)
        self._ref_s = max(self._ref_s, latched)
        if s.no_command:
            self._latches.append(
                LatchReport(latched_s=latched, seq=None, sent_s=None, arrived_s=None)
            )
            return
        self._latches.append(
            LatchReport(
                latched_s=latched,
                seq=self._seq(s.seq),
                sent_s=unwrap_s(e.sent_s, latched),
                arrived_s=unwrap_s(m.arrived_s, latched),
            )
        )
