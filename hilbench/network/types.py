"""The value types the network's parts share: a frame offered to the wire, a restbus source,
a delivery, the medium's counters and the arbitration order."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

__all__ = ["Delivery", "MediumCounters", "RestbusSource", "WireFrame", "arbitration_key"]


@dataclass(frozen=True, slots=True)
class WireFrame:
    """One frame offered to the bus: what arbitration and the wire need to know.

    ``t_queued`` is the bench time (s) it enters its sender's transmit queue; each ``sender``
    has one queue.  ``data`` is the payload (a remote frame has none and requests ``dlc``
    bytes).  ``tag`` is the owner's handle (the bench's message, say), carried through the
    medium untouched.
    """

    t_queued: float
    sender: str
    arbitration_id: int
    data: bytes = b""
    is_extended: bool = False
    is_remote: bool = False
    is_fd: bool = False
    brs: bool = False
    dlc: int | None = None
    tag: object = None


@runtime_checkable
class RestbusSource(Protocol):
    """Background traffic: frames in bench time from senders of its own.

    ``load`` is the source's long-run share of the bus (0-1) at the bit rates it was built
    for."""

    name: str
    load: float

    def frames_until(self, t_end: float) -> Iterator[WireFrame]:
        """Every frame not yet yielded whose ``t_queued <= t_end``, in time order."""
        ...


def arbitration_key(frame: WireFrame) -> int:
    """The frame's arbitration field as an int: the lower key wins (dominant 0 beats 1).

    Bits in wire order: ID-A (11), RTR of a base frame or SRR (1) of an extended one, IDE,
    ID-B (18), RTR of an extended frame.  A base frame beats an extended one with the same
    11-bit prefix; a data frame beats a remote frame of the same identifier (FD frames send a
    dominant RRS where RTR stands).
    """
    rtr = 1 if frame.is_remote else 0
    if frame.is_extended:
        ident = frame.arbitration_id
        return ((((ident >> 18) << 2 | 0b11) << 18 | (ident & 0x3FFFF)) << 1) | rtr
    return (frame.arbitration_id << 2 | rtr << 1) << 19


@dataclass(frozen=True, slots=True)
class Delivery:
    """A frame that reached its receivers: when it started (SOF of the good attempt) and ended
    (end of EOF), and how many attempts it took (1 + retransmissions)."""

    frame: WireFrame
    t_start: float
    t_delivered: float
    attempts: int

    @property
    def latency_s(self) -> float:
        """Queueing + arbitration wait + wire time (s)."""
        return self.t_delivered - self.frame.t_queued


@dataclass
class MediumCounters:
    """What the bus did: frames delivered, error frames, frames that lost at least one
    arbitration, frames dropped at a full queue, bus-off events."""

    frames: int = 0
    error_frames: int = 0
    arbitration_waits: int = 0
    queue_drops: int = 0
    bus_off: int = 0
    busy_s: float = 0.0
