"""Typed bench messages: one frozen dataclass per frame kind of ``dbc/hilbench.dbc``.

The Python side is in SI units (s, m, rad, m/s, rad/s, m/s^2); the codec converts to the wire
(us stamps, scaled integers).  Encoding wraps the unbounded counters (``seq`` mod 2^16,
``tick`` mod 2^32, sample ``counter`` mod 2^8, stamps mod 2^32 us) and saturates the counts
documented as saturating (``overwritten``, ``deadline_misses``); every other value outside
its DBC range is refused.  A decoded message holds the *wire* values: stamps wrapped into
[0, 4294.967296) s, ``seq`` in [0, 65536) -- unwrap them with :mod:`hilbench.bus.wrap` or
the assemblers in :mod:`hilbench.bus.domain`.

Every message is E2E-protected (alive counter + CRC8, docs/can.md) and has two keyword-only
fields that take no part in equality: ``alive`` (the alive counter; ``None`` on encode lets
the codec count) and ``e2e`` (set by decode: CRC and counter verdict).  The six ``VEH_*``
frames of one state sample are tied by equal alive counters (as the three ``SBW_Status*``
frames of one latch report are).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum, IntEnum
from typing import ClassVar

from hilbench.bus.e2e import E2EStatus

__all__ = [
    "BusMessage",
    "ClockAck",
    "ClockTick",
    "E2EMessage",
    "FieldKind",
    "FieldSpec",
    "GwDiag",
    "GwFault",
    "Heartbeat",
    "NodeId",
    "NodeState",
    "SafeReaction",
    "SbwArrival",
    "SbwFault",
    "SbwStatus",
    "SbwStatusEcho",
    "SbwStatusMailbox",
    "SbwTargetAngle",
    "TargetAngle",
    "TickPhase",
    "VcuTargetAngle",
    "VehHeading",
    "VehLateral",
    "VehPosition",
    "VehStamp",
    "VehSteering",
    "VehVelocity",
]


class _WireEnum(IntEnum):
    """A 4-bit enum signal.  Values without a name decode to a ``RESERVED_<n>`` pseudo-member
    (a frame with a bad CRC must still decode, so an unknown value cannot raise)."""

    @classmethod
    def _missing_(cls, value: object) -> _WireEnum | None:
        if isinstance(value, int) and 0 <= value < 16:
            member = int.__new__(cls, value)
            member._name_ = f"RESERVED_{value}"
            member._value_ = value
            return cls._value2member_map_.setdefault(value, member)  # type: ignore[return-value]
        return None


class NodeId(_WireEnum):
    """Bench node ids (DBC attribute ``NodeId``; CLK_Ack ``NodeId`` signal)."""

    VCU = 1
    GW = 2
    SBW = 3


class NodeState(_WireEnum):
    """Heartbeat node state."""

    INIT = 0
    READY = 1
    RUNNING = 2
    STOPPING = 3
    FAULT = 4


class TickPhase(_WireEnum):
    """Lockstep protocol step carried by CLK_Tick (and echoed by CLK_Ack).

    ``SAMPLE``: the state for t_k is on the bus, the VCU computes and sends its command;
    ``RELEASE``: an SBW cycle start without a VCU sample (SBW cycle shorter than Ts): the
    gateway releases what is due before it; ``START``: the run begins; ``STOP``: it ends.
    """

    SAMPLE = 0
    RELEASE = 1
    START = 2
    STOP = 3


class GwFault(_WireEnum):
    """Fault the gateway injected into one command (GW_Diag ``FaultCode``, docs/faults.md).

    ``DROP`` Bernoulli loss (``faults.loss``), ``DUPLICATE`` a second copy forwarded right
    after the first, ``CORRUPT`` bits flipped in one forwarded copy, ``EXTRA_DELAY`` the
    reorder delay added, ``BURST_DROP`` lost in the Gilbert-Elliott channel, ``OUTAGE``
    dropped because its release fell inside an outage window.
    """

    NONE = 0
    DROP = 1
    DUPLICATE = 2
    CORRUPT = 3
    EXTRA_DELAY = 4
    BURST_DROP = 5
    OUTAGE = 6


class SafeReaction(_WireEnum):
    """SBW safe reaction state (SBW_Fault ``SafeReaction``): none, or the configured one."""

    NONE = 0
    HOLD = 1
    RAMP_TO_ZERO = 2


class FieldKind(Enum):
    """How a dataclass field maps to its DBC signal."""

    PHYS = "phys"  # float, physical value, cantools scaling
    WRAP = "wrap"  # int >= 0, wrapped modulo 2^(signal length)
    SAT = "sat"  # int >= 0, saturated at the signal maximum
    STAMP = "stamp"  # float s <-> uint32 us, wrapped modulo 2^32
    DURATION = "duration"  # float s <-> us, range-checked (not wrapped)
    ENUM = "enum"  # _WireEnum
    BOOL = "bool"  # bool <-> 1-bit


@dataclass(frozen=True, slots=True)
class FieldSpec:
    """One dataclass field <-> one DBC signal."""

    attr: str
    signal: str
    kind: FieldKind
    enum: type[_WireEnum] | None = None


_K = FieldKind


@dataclass(frozen=True, slots=True)
class BusMessage:
    """Base of all bench messages. ``FRAME`` names the DBC message."""

    FRAME: ClassVar[str] = ""
    FIELDS: ClassVar[tuple[FieldSpec, ...]] = ()

    def frame_name(self) -> str:
        """The DBC message this instance encodes to."""
        return self.FRAME


@dataclass(frozen=True, slots=True)
class E2EMessage(BusMessage):
    """A message with an alive counter and a CRC8 (see :mod:`hilbench.bus.e2e`)."""

    alive: int | None = field(default=None, kw_only=True, compare=False)
    e2e: E2EStatus | None = field(default=None, kw_only=True, compare=False)


# --- lockstep clock -------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class ClockTick(E2EMessage):
    """CLK_Tick from the plant (clock master): tick index k and protocol phase."""

    FRAME: ClassVar[str] = "CLK_Tick"
    FIELDS: ClassVar[tuple[FieldSpec, ...]] = (
        FieldSpec("tick", "TickIndex", _K.WRAP),
        FieldSpec("phase", "Phase", _K.ENUM, TickPhase),
    )
    tick: int
    phase: TickPhase = TickPhase.SAMPLE


@dataclass(frozen=True, slots=True)
class ClockAck(E2EMessage):
    """CLK_Ack_<node>: ``node`` has handled tick ``tick`` (its own frame ID per node)."""

    FIELDS: ClassVar[tuple[FieldSpec, ...]] = (
        FieldSpec("node", "NodeId", _K.ENUM, NodeId),
        FieldSpec("tick", "TickIndex", _K.WRAP),
        FieldSpec("phase", "Phase", _K.ENUM, TickPhase),
    )
    node: NodeId
    tick: int
    phase: TickPhase = TickPhase.SAMPLE

    def frame_name(self) -> str:
        return f"CLK_Ack_{NodeId(self.node).name}"


# --- command path ---------------------------------------------------------------------------

_TARGET_FIELDS = (
    FieldSpec("seq", "Seq", _K.WRAP),
    FieldSpec("angle", "TargetAngle", _K.PHYS),
    FieldSpec("sent_s", "SendTime", _K.STAMP),
)


@dataclass(frozen=True, slots=True)
class TargetAngle(E2EMessage):
    """Target front-wheel angle ``angle`` (rad, + left), command ``seq``, VCU send stamp (s)."""

    FIELDS: ClassVar[tuple[FieldSpec, ...]] = _TARGET_FIELDS
    seq: int
    angle: float
    sent_s: float


@dataclass(frozen=True, slots=True)
class VcuTargetAngle(TargetAngle):
    """VCU -> gateway command (CAN FD, 12 bytes)."""

    FRAME: ClassVar[str] = "VCU_TargetAngle"


@dataclass(frozen=True, slots=True)
class SbwTargetAngle(TargetAngle):
    """Gateway -> SBW forward of a VcuTargetAngle, payload bytes unchanged."""

    FRAME: ClassVar[str] = "SBW_TargetAngle"


# --- SBW feedback ---------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class SbwStatus(E2EMessage):
    """Latch report 1/3 (per SBW cycle): latch time, applied seq, flags."""

    FRAME: ClassVar[str] = "SBW_Status"
    FIELDS: ClassVar[tuple[FieldSpec, ...]] = (
        FieldSpec("latched_s", "LatchTime", _K.STAMP),
        FieldSpec("seq", "AppliedSeq", _K.WRAP),
        FieldSpec("no_command", "NoCommand", _K.BOOL),
        FieldSpec("fresh", "Fresh", _K.BOOL),
        FieldSpec("crc_fault", "CrcFault", _K.BOOL),
        FieldSpec("counter_fault", "CounterFault", _K.BOOL),
    )
    latched_s: float
    seq: int
    no_command: bool = False
    fresh: bool = True
    crc_fault: bool = False
    counter_fault: bool = False


@dataclass(frozen=True, slots=True)
class SbwStatusEcho(E2EMessage):
    """Latch report 2/3: the applied command's VCU send stamp, echoed (s)."""

    FRAME: ClassVar[str] = "SBW_StatusEcho"
    FIELDS: ClassVar[tuple[FieldSpec, ...]] = (
        FieldSpec("seq", "AppliedSeq", _K.WRAP),
        FieldSpec("sent_s", "SentEcho", _K.STAMP),
    )
    seq: int
    sent_s: float


@dataclass(frozen=True, slots=True)
class SbwStatusMailbox(E2EMessage):
    """Latch report 3/3: arrival of the applied command; frames overwritten this cycle."""

    FRAME: ClassVar[str] = "SBW_StatusMailbox"
    FIELDS: ClassVar[tuple[FieldSpec, ...]] = (
        FieldSpec("seq", "AppliedSeq", _K.WRAP),
        FieldSpec("arrived_s", "ArrivalTime", _K.STAMP),
        FieldSpec("overwritten", "Overwritten", _K.SAT),
    )
    seq: int
    arrived_s: float
    overwritten: int = 0


@dataclass(frozen=True, slots=True)
class SbwArrival(E2EMessage):
    """Arrival report: command ``seq`` reached the SBW mailbox at ``arrived_s`` (s)."""

    FRAME: ClassVar[str] = "SBW_Arrival"
    FIELDS: ClassVar[tuple[FieldSpec, ...]] = (
        FieldSpec("seq", "Seq", _K.WRAP),
        FieldSpec("arrived_s", "ArrivalTime", _K.STAMP),
    )
    seq: int
    arrived_s: float


@dataclass(frozen=True, slots=True)
class SbwFault(E2EMessage):
    """SBW fault account (event: sent at a cycle start when one of its values changed).

    Cumulative counts since the start of the run, wrapping at 2^16 on the wire:
    ``rejected_crc`` target-angle frames rejected for a bad CRC, ``rejected_counter`` rejected
    for a repeated or implausible alive counter, ``safe_reactions`` entries into the safe
    reaction; ``reaction`` the current safe-reaction state.
    """

    FRAME: ClassVar[str] = "SBW_Fault"
    FIELDS: ClassVar[tuple[FieldSpec, ...]] = (
        FieldSpec("rejected_crc", "RejectedCrc", _K.WRAP),
        FieldSpec("rejected_counter", "RejectedCounter", _K.WRAP),
        FieldSpec("safe_reactions", "SafeReactions", _K.WRAP),
        FieldSpec("reaction", "SafeReaction", _K.ENUM, SafeReaction),
    )
    rejected_crc: int
    rejected_counter: int
    safe_reactions: int
    reaction: SafeReaction = SafeReaction.NONE


# --- vehicle state (E2E; the six frames of one sample carry equal alive counters) -----------


@dataclass(frozen=True, slots=True)
class VehStamp(E2EMessage):
    """Sample time t_k (s) of the state frames with the same alive counter; lateral accel."""

    FRAME: ClassVar[str] = "VEH_Stamp"
    FIELDS: ClassVar[tuple[FieldSpec, ...]] = (
        FieldSpec("t_s", "SampleTime", _K.STAMP),
        FieldSpec("ay", "Ay", _K.PHYS),
    )
    t_s: float
    ay: float


@dataclass(frozen=True, slots=True)
class VehPosition(E2EMessage):
    """Ground-frame CG position x, y (m)."""

    FRAME: ClassVar[str] = "VEH_Position"
    FIELDS: ClassVar[tuple[FieldSpec, ...]] = (
        FieldSpec("x", "X", _K.PHYS),
        FieldSpec("y", "Y", _K.PHYS),
    )
    x: float
    y: float


@dataclass(frozen=True, slots=True)
class VehHeading(E2EMessage):
    """Yaw ``psi`` (rad, unwrapped)."""

    FRAME: ClassVar[str] = "VEH_Heading"
    FIELDS: ClassVar[tuple[FieldSpec, ...]] = (FieldSpec("psi", "Psi", _K.PHYS),)
    psi: float


@dataclass(frozen=True, slots=True)
class VehVelocity(E2EMessage):
    """Body-frame longitudinal CG velocity ``vx`` (m/s)."""

    FRAME: ClassVar[str] = "VEH_Velocity"
    FIELDS: ClassVar[tuple[FieldSpec, ...]] = (FieldSpec("vx", "Vx", _K.PHYS),)
    vx: float


@dataclass(frozen=True, slots=True)
class VehLateral(E2EMessage):
    """The lateral-dynamics states: body-frame ``vy`` (m/s) and yaw rate ``r`` (rad/s)."""

    FRAME: ClassVar[str] = "VEH_Lateral"
    FIELDS: ClassVar[tuple[FieldSpec, ...]] = (
        FieldSpec("vy", "Vy", _K.PHYS),
        FieldSpec("r", "YawRate", _K.PHYS),
    )
    vy: float
    r: float


@dataclass(frozen=True, slots=True)
class VehSteering(E2EMessage):
    """Actual front-wheel angle ``delta`` (rad) and its rate (rad/s)."""

    FRAME: ClassVar[str] = "VEH_Steering"
    FIELDS: ClassVar[tuple[FieldSpec, ...]] = (
        FieldSpec("delta", "Delta", _K.PHYS),
        FieldSpec("delta_rate", "DeltaRate", _K.PHYS),
    )
    delta: float
    delta_rate: float


# --- diagnostics and heartbeats -------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class GwDiag(E2EMessage):
    """Gateway ground truth per command: the drawn ``delay_s`` (s) and injected fault."""

    FRAME: ClassVar[str] = "GW_Diag"
    FIELDS: ClassVar[tuple[FieldSpec, ...]] = (
        FieldSpec("seq", "Seq", _K.WRAP),
        FieldSpec("delay_s", "Delay", _K.DURATION),
        FieldSpec("fault", "FaultCode", _K.ENUM, GwFault),
    )
    seq: int
    delay_s: float
    fault: GwFault = GwFault.NONE


@dataclass(frozen=True, slots=True)
class Heartbeat(E2EMessage):
    """HB_<node>: node state and realtime deadline misses (saturating at 65535)."""

    FIELDS: ClassVar[tuple[FieldSpec, ...]] = (
        FieldSpec("state", "State", _K.ENUM, NodeState),
        FieldSpec("deadline_misses", "DeadlineMisses", _K.SAT),
    )
    node: NodeId
    state: NodeState
    deadline_misses: int = 0

    def frame_name(self) -> str:
        return f"HB_{NodeId(self.node).name}"
