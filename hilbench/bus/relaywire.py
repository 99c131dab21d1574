"""The record a bench node hands to the bus-timing relay of a realtime run (hilbench.nodes.relay):
one CAN frame and the wall time the node sent it, in a fixed 80 bytes, on a local stream
socket."""

from __future__ import annotations

import struct
from typing import NamedTuple

import can

__all__ = ["RECORD", "Record", "pack_record", "unpack_record"]

RECORD = struct.Struct("<dBBBBI64s")
"""One frame from a node to the relay: the wall time the node sent it (``time.time()``),
sender index (BENCH_NODES), flags, DLC, data length, identifier, data (padded to 64 bytes)."""
_EXT, _REMOTE, _FD, _BRS, _ESI = 1, 2, 4, 8, 16
_CLOCK = 32  # a clock frame the node sent to the host bus itself: not for the medium


class Record(NamedTuple):
    sender: int
    """The sender's index in BENCH_NODES."""
    msg: can.Message
    clock: bool
    """A clock frame the node sent to the host bus itself (not for the medium)."""
    sent: float
    """The wall time (``time.time()``) the node sent it: when it joins its queue on the
    medium, however late the relay reads it."""


def pack_record(msg: can.Message, sender: int, sent: float, *, clock: bool = False) -> bytes:
    flags = (
        (_CLOCK if clock else 0)
        | (_EXT if msg.is_extended_id else 0)
        | (_REMOTE if msg.is_remote_frame else 0)
        | (_FD if msg.is_fd else 0)
        | (_BRS if msg.bitrate_switch else 0)
        | (_ESI if msg.error_state_indicator else 0)
    )
    data = bytes(msg.data or b"")
    return RECORD.pack(sent, sender, flags, int(msg.dlc), len(data), msg.arbitration_id, data)


def unpack_record(record: bytes) -> Record:
    sent, sender, flags, dlc, length, ident, data = RECORD.unpack(record)
    msg = can.Message(
        arbitration_id=ident,
        is_extended_id=bool(flags & _EXT),
        is_remote_frame=bool(flags & _REMOTE),
        is_fd=bool(flags & _FD),
        bitrate_switch=bool(flags & _BRS),
        error_state_indicator=bool(flags & _ESI),
        dlc=dlc,
        data=None if flags & _REMOTE else data[: min(length, 64)],
        check=False,
    )
    return Record(sender, msg, bool(flags & _CLOCK), sent)
