"""Bus messages <-> the value types of the bench (``VehicleState``, ``hilbench.delay.types``).

Sending side: plain functions that build the messages (wire wrapping is done by the codec).
Receiving side: small assemblers that put multi-frame records back together and unwrap
stamps and sequence numbers against a running reference (the newest value seen), which is
valid as long as consecutive records are less than half a wrap period apart (35.8 min for
stamps, 32768 for sequence numbers).

Assemblers judge every decoded frame with a :class:`~hilbench.bus.e2e.CounterGuard` per
message (:class:`StreamGuards`): frames with a bad CRC, a repeated counter or a jump no
window explains are not used (counted in ``rejected``); only accepted frames move a guard,
so a stray frame on one of our IDs cannot shift the genuine sequence.  A message built in
Python (``e2e`` None, never on the wire) is taken as is.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

from hilbench.bus.e2e import CounterGuard, E2EVerdict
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
    VehLateral,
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
    "LatchAssembler",
    "LatchParts",
    "StateAssembler",
    "StateFrames",
    "StreamGuards",
    "arrival_to_message",
    "command_to_message",
    "latch_to_messages",
    "message_to_command",
    "quantise_us",
    "state_to_messages",
]

StateFrames = tuple[VehStamp, VehPosition, VehHeading, VehVelocity, VehLateral, VehSteering]
_STATE_KINDS = (VehStamp, VehPosition, VehHeading, VehVelocity, VehLateral, VehSteering)
_TIE_MODULO = 16  # the state frames of one sample are tied by their 4-bit alive counter
#: Receive tolerance of the guards of cyclic frames: up to 2 frames lost in a row still pass.
CYCLIC_WINDOW = 3


def quantise_us(t_s: float) -> float:
    """``t_s`` rounded to the microsecond, as the wire carries it (s)."""
    return round(t_s * 1e6) * 1e-6


class StreamGuards:
    """One :class:`CounterGuard` per message name (window ``window``, no late frames).

    :meth:`judge` returns the verdict on a decoded message and updates its stream's guard;
    ``rejected_crc`` and ``rejected_counter`` count the refusals.
    """

    def __init__(self, window: int = CYCLIC_WINDOW, late: int = 0) -> None:
        self.window = window
        self.late = late
        self._guards: dict[str, CounterGuard] = {}
        self.rejected_crc = 0
        self.rejected_counter = 0

    def guard(self, name: str) -> CounterGuard:
        """The guard of message ``name`` (created on first use)."""
        g = self._guards.get(name)
        if g is None:
            g = self._guards[name] = CounterGuard(self.window, self.late)
        return g

    def check(self, msg: BusMessage) -> E2EVerdict:
        """The verdict on ``msg`` without changing any state."""
        if not isinstance(msg, E2EMessage) or msg.e2e is None or msg.alive is None:
            return E2EVerdict.OK
        return self.guard(msg.frame_name()).check(msg.alive, msg.e2e.crc_ok)

    def update(self, msg: BusMessage, verdict: E2EVerdict) -> None:
        """Take ``verdict`` on ``msg`` into its guard and the counts."""
        if not isinstance(msg, E2EMessage) or msg.e2e is None or msg.alive is None:
            return
        self.guard(msg.frame_name()).update(msg.alive, verdict)
        if verdict is E2EVerdict.BAD_CRC:
            self.rejected_crc += 1
        elif not verdict.accepted:
            self.rejected_counter += 1

    def judge(self, msg: BusMessage) -> bool:
        """True if ``msg`` is accepted (its guard updated either way): :meth:`check` then
        :meth:`update`, with one guard lookup."""
        if not isinstance(msg, E2EMessage) or msg.e2e is None or msg.alive is None:
            return True
        guard = self.guard(msg.frame_name())
        verdict = guard.check(msg.alive, msg.e2e.crc_ok)
        guard.update(msg.alive, verdict)
        if verdict is E2EVerdict.BAD_CRC:
            self.rejected_crc += 1
        elif not verdict.accepted:
            self.rejected_counter += 1
        return verdict.accepted

    @property
    def rejected(self) -> int:
        """Frames refused so far."""
        return self.rejected_crc + self.rejected_counter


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
    """The six VEH_* frames of one state sample, tied by the alive counter ``counter`` mod 16.

    Sample k is sent with ``counter = k``, so each message's alive counter also steps by one
    per frame.  The axle slip angles and forces of ``VehicleState`` are not on the bus.
    """
    a = counter % _TIE_MODULO
    return (
        VehStamp(state.t, state.ay, alive=a),
        VehPosition(state.x, state.y, alive=a),
        VehHeading(state.psi, alive=a),
        VehVelocity(state.vx, alive=a),
        VehLateral(state.vy, state.r, alive=a),
        VehSteering(state.delta, state.delta_rate, alive=a),
    )


@dataclass(slots=True)
class _PendingSample:
    stamp: VehStamp | None = None
    pos: VehPosition | None = None
    head: VehHeading | None = None
    vel: VehVelocity | None = None
    lat: VehLateral | None = None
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
        elif isinstance(msg, VehLateral):
            self.lat = msg
        elif isinstance(msg, VehSteering):
            self.steer = msg


class StateAssembler:
    """Collects VEH_* frames; returns the ``VehicleState`` once a sample is complete.

    A sample is complete when all six frames with one alive counter have arrived, in any
    order, each accepted by its stream's guard (:class:`StreamGuards`: good CRC, counter
    moved by 1..``window``).  A complete sample whose time does not advance past the
    previous one is stale: it is refused and counted in ``stale``.  At most ``max_pending``
    incomplete samples are kept (oldest dropped, counted in ``dropped``), so memory stays
    bounded.  The sample time is unwrapped near the previous sample's time (initially
    ``reference_s``).
    """

    def __init__(
        self, reference_s: float = 0.0, max_pending: int = 4, window: int = CYCLIC_WINDOW
    ) -> None:
        self._reference_s = reference_s
        self._last_t: float | None = None
        self._max_pending = max(1, max_pending)
        self._pending: OrderedDict[int, _PendingSample] = OrderedDict()
        self.guards = StreamGuards(window)
        self.dropped = 0
        self.stale = 0

    @property
    def rejected(self) -> int:
        """State frames refused by their guards (bad CRC, repeated or jumping counter)."""
        return self.guards.rejected

    def add(self, msg: BusMessage) -> VehicleState | None:
        """Feed one decoded message (others than VEH_* are ignored)."""
        if not isinstance(msg, _STATE_KINDS):
            return None
        if not self.guards.judge(msg):
            return None
        key = (msg.alive if msg.alive is not None else 0) % _TIE_MODULO
        p = self._pending.setdefault(key, _PendingSample())
        p.put(msg)
        stamp, pos, head, vel, lat, steer = p.stamp, p.pos, p.head, p.vel, p.lat, p.steer
        if (
            stamp is None
            or pos is None
            or head is None
            or vel is None
            or lat is None
            or steer is None
        ):
            while len(self._pending) > self._max_pending:
                self._pending.popitem(last=False)
                self.dropped += 1
            return None
        del self._pending[key]
        t = unwrap_s(stamp.t_s, self._reference_s)
        if self._last_t is not None and t <= self._last_t:
            self.stale += 1
            return None
        self._reference_s = self._last_t = t
        return VehicleState(
            t=t,
            x=pos.x,
            y=pos.y,
            psi=head.psi,
            vx=vel.vx,
            vy=lat.vy,
            r=lat.r,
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


@dataclass(frozen=True, slots=True)
class LatchParts:
    """The three frames of one SBW latch report (one alive counter)."""

    status: SbwStatus
    echo: SbwStatusEcho
    mailbox: SbwStatusMailbox

    def report(self, reference_s: float, seq_reference: int) -> LatchReport:
        """The report, its stamps unwrapped against ``reference_s`` (the latch's for the
        send and arrival stamps) and its seq against ``seq_reference``."""
        s = self.status
        latched = unwrap_s(s.latched_s, reference_s)
        if s.no_command:
            return LatchReport(latched_s=latched, seq=None, sent_s=None, arrived_s=None)
        return LatchReport(
            latched_s=latched,
            seq=unwrap_seq(s.seq, seq_reference, SEQ_BITS),
            sent_s=unwrap_s(self.echo.sent_s, latched),
            arrived_s=unwrap_s(self.mailbox.arrived_s, latched),
        )


StatusPart = SbwStatus | SbwStatusEcho | SbwStatusMailbox


class LatchAssembler:
    """Puts SBW_Status, SBW_StatusEcho and SBW_StatusMailbox back together by alive counter.

    The one assembler of latch reports: the VCU (:class:`FeedbackAssembler`), the log decoder
    (``hilbench.replay``) and the live view use it.  With ``max_pending`` the oldest
    incomplete reports beyond it are dropped and counted in ``dropped``.
    """

    def __init__(self, max_pending: int | None = None) -> None:
        self._pending: OrderedDict[int, dict[str, StatusPart]] = OrderedDict()
        self._max = max_pending
        self.dropped = 0

    def reset(self) -> None:
        """Forget every incomplete report."""
        self._pending.clear()

    def add(self, msg: StatusPart) -> LatchParts | None:
        """Feed one accepted status frame; the three parts once they are all in."""
        key = msg.alive if msg.alive is not None else -1
        parts = self._pending.setdefault(key, {})
        parts[msg.frame_name()] = msg
        s, e, m = (parts.get(n) for n in ("SBW_Status", "SBW_StatusEcho", "SBW_StatusMailbox"))
        if (
            isinstance(s, SbwStatus)
            and isinstance(e, SbwStatusEcho)
            and isinstance(m, SbwStatusMailbox)
        ):
            del self._pending[key]
            return LatchParts(status=s, echo=e, mailbox=m)
        while self._max is not None and len(self._pending) > self._max:
            self._pending.popitem(last=False)
            self.dropped += 1
        return None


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
        self._parts = LatchAssembler(max_pending=8)
        self._arrivals: list[ArrivalReport] = []
        self._latches: list[LatchReport] = []
        self.guards = StreamGuards()
        self._mismatched = 0

    @property
    def rejected(self) -> int:
        """Feedback frames refused by their guards (bad CRC, repeated or jumping counter)."""
        return self.guards.rejected

    @property
    def unmatched(self) -> int:
        """Arrivals of unknown commands, latch reports whose parts disagree or never met."""
        return self._mismatched + self._parts.dropped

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
        if not self.guards.judge(msg):
            return True
        if isinstance(msg, SbwArrival):
            self._add_arrival(msg)
            return True
        parts = self._parts.add(msg)
        if parts is not None:
            self._complete(parts)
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
            self._mismatched += 1
            return
        arrived = unwrap_s(msg.arrived_s, sent)
        self._ref_s = max(self._ref_s, arrived)
        self._arrivals.append(ArrivalReport(seq=seq, sent_s=sent, arrived_s=arrived))

    def _complete(self, p: LatchParts) -> None:
        if not p.status.seq == p.echo.seq == p.mailbox.seq:
            self._mismatched += 1
            return
        report = p.report(self._ref_s, self._ref_seq)
        self._ref_s = max(self._ref_s, report.latched_s)
        self._latches.append(report)
