"""The record a bench node hands to the bus-timing relay of a realtime run (hilbench.nodes.relay):
one CAN frame in a fixed 72 bytes, on a local stream socket."""

from __future__ import annotations

import struct

import can

__all__ = ["RECORD", "pack_record", "unpack_record"]

RECORD = struct.Struct("<BBBBI64s")
"""One frame from a node to the relay: sender index (BENCH_NODES), flags, DLC, data length,
identifier, data (padded to 64 bytes)."""
_EXT, _REMOTE, _FD, _BRS, _ESI = 1, 2, 4, 8, 16
_CLOCK = 32  # a clock frame the node sent to the host bus itself: not for the medium


def pack_record(msg: can.Message, sender: int, *, clock: bool = False) -> bytes:
    flags = (
        (_CLOCK if clock else 0)
        | (_EXT if msg.is_extended_id else 0)
        | (_REMOTE if msg.is_remote_frame else 0)
        | (_FD if msg.is_fd else 0)
        | (_BRS if msg.bitrate_switch else 0)
        | (_ESI if msg.error_state_indicator else 0)
    )
    data = bytes(msg.data or b"")
    return RECORD.pack(sender, flags, int(msg.dlc), len(data), msg.arbitration_id, data)


def unpack_record(record: bytes) -> tuple[int, can.Message, bool]:
    """(sender index, the frame, whether it is a clock frame the node sent directly)."""
    sender, flags, dlc, length, ident, data = RECORD.unpack(record)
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
    return sender, msg, bool(flags & _CLOCK)
