"""The ``udp-netns`` bus: python-can's ``udp_multicast`` with receive filters applied early.

python-can's ``UdpMulticastBus`` turns every datagram into a checked ``can.Message`` (a
``select``, a ``recvmsg``, msgpack, ``Message(check=True)``) before ``BusABC.recv`` applies
the receive filters, so each of the four bench processes pays that for all ~16 frames of a
period, the gateway for 13 it ignores.  :class:`FilteredUdpMulticastBus` is the same bus on
the same wire format (it interoperates with plain ``udp_multicast`` peers, e.g. the fuzzer)
with a leaner receive path:

* the socket is read with ``MSG_DONTWAIT`` first; ``select`` only when nothing is queued;
* exact-ID filters also go into the kernel as a classic BPF socket filter
  (:func:`bpf_program`): a datagram of another ID never wakes the process.  The program reads
  the ID where python-can's msgpack layout puts it and accepts anything that does not have
  that layout, so it can only drop frames the filters would drop;
* the arbitration id of the unpacked datagram is matched against the filters (exact-ID
  filters by set lookup, others by python-can's rule) *before* a ``can.Message`` is built;
* the receive stamp is the kernel's (``SO_TIMESTAMPNS``), as python-can takes it.

A datagram that is not a python-can frame raises ``can.CanOperationError`` as on the
original bus.  Anything the lean path cannot handle (no ``SO_TIMESTAMPNS``) falls back to the
original ``_recv_internal``.
"""

from __future__ import annotations

import contextlib
import ctypes
import select
import socket
import struct
import time
from typing import Any

import can
import msgpack  # type: ignore[import-untyped]
from can.interfaces.udp_multicast import UdpMulticastBus
from can.typechecking import CanFilters

from hilbench.bus.inproc import exact_ids

__all__ = ["FilteredUdpMulticastBus", "bpf_program"]

_SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35)
_SO_ATTACH_FILTER = getattr(socket, "SO_ATTACH_FILTER", 26)
_SO_DETACH_FILTER = getattr(socket, "SO_DETACH_FILTER", 27)
# Linux's IP_MULTICAST_ALL (linux/in.h): 1 by default, so a socket bound to ('', port) also
# receives every group another socket of the namespace joined; 0: only its own group.
_IP_MULTICAST_ALL = getattr(socket, "IP_MULTICAST_ALL", 49)

# python-can's pack_message: a msgpack fixmap of 11 entries whose first key is "timestamp"
# (a float64) and second "arbitration_id".  Offsets from the UDP header (a socket filter of a
# UDP socket sees the datagram from its UDP header: 8 bytes, then the payload).
_UDP_HDR = 8
_MAP_AT, _MAP = _UDP_HDR + 0, 0x8B  # fixmap, 11 entries
_FLOAT_AT, _FLOAT = _UDP_HDR + 11, 0xCB  # float64 timestamp
_KEY_AT, _KEY = _UDP_HDR + 20, 0xAE  # fixstr of 14: "arbitration_id"
_ID_AT = _UDP_HDR + 35  # the id: positive fixint, or 0xCC uint8, or 0xCD uint16 (big-endian)

# classic BPF opcodes (linux/filter.h)
_LDB, _LDH, _JEQ, _JGE, _JA, _RET = 0x30, 0x28, 0x15, 0x35, 0x05, 0x06
_ACCEPT, _DROP = 0xFFFF_FFFF, 0


def bpf_program(ids: frozenset[int]) -> list[tuple[int, int, int, int]]:
    """A classic BPF socket filter ((code, jt, jf, k) instructions) that drops a python-can
    udp_multicast datagram whose arbitration ID is not in ``ids`` and accepts everything else
    (any datagram without python-can's layout, a uint32 ID: the receive path decides)."""
    prog: list[tuple[int, int, int, int]] = []
    accept: list[int] = []  # indexes of jumps to patch to the accept instruction

    def jump_if_not(at: int, value: int) -> None:
        prog.append((_LDB, 0, 0, at))
        accept.append(len(prog))
        prog.append((_JEQ, 0, 0, value))  # jf -> accept (patched)

    jump_if_not(_MAP_AT, _MAP)
    jump_if_not(_FLOAT_AT, _FLOAT)
    jump_if_not(_KEY_AT, _KEY)
    prog.append((_LDB, 0, 0, _ID_AT))
    prog.append((_JGE, 1, 0, 0x80))  # fixint: A is the id
    to_cmp = [len(prog)]
    prog.append((_JA, 0, 0, 0))  # -> compare (patched)
    prog.append((_JEQ, 0, 2, 0xCC))
    prog.append((_LDB, 0, 0, _ID_AT + 1))
    to_cmp.append(len(prog))
    prog.append((_JA, 0, 0, 0))
    accept.append(len(prog))
    prog.append((_JEQ, 0, 0, 0xCD))  # anything else (uint32 ids): accept
    prog.append((_LDH, 0, 0, _ID_AT + 1))
    cmp_at = len(prog)
    for i in sorted(ids):
        accept.append(len(prog))
        prog.append((_JEQ, 0, 0, i))  # jt -> accept (patched)
    prog.append((_RET, 0, 0, _DROP))
    acc = len(prog)
    prog.append((_RET, 0, 0, _ACCEPT))
    for j in to_cmp:
        code, jt, jf, _ = prog[j]
        prog[j] = (code, jt, jf, cmp_at - j - 1)
    for j in accept:
        code, jt, jf, k = prog[j]
        rel = acc - j - 1
        if j >= cmp_at:
            prog[j] = (code, rel, 0, k)  # id matched: accept
        else:
            prog[j] = (code, 0, rel, k)  # layout not python-can's: accept
    if any(max(jt, jf) > 255 for _, jt, jf, _ in prog):
        raise ValueError("too many ids for one BPF program")
    return prog


def _attach(sock: socket.socket, prog: list[tuple[int, int, int, int]] | None) -> bool:
    """Attach ``prog`` to ``sock`` (None: detach); False where the kernel refuses."""
    try:
        if prog is None:
            sock.setsockopt(socket.SOL_SOCKET, _SO_DETACH_FILTER, 0)
            return True
        code = b"".join(struct.pack("HBBI", *ins) for ins in prog)
        buf = ctypes.create_string_buffer(code)
        fprog = struct.pack("HL", len(prog), ctypes.addressof(buf))
        sock.setsockopt(socket.SOL_SOCKET, _SO_ATTACH_FILTER, fprog)
        return True
    except (OSError, ValueError):
        return False


class FilteredUdpMulticastBus(UdpMulticastBus):
    """``UdpMulticastBus`` whose receive path drops filtered frames before building them."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self._ids: frozenset[tuple[int, bool]] | None = None
        self._general = False
        super().__init__(*args, **kwargs)
        mc = self._multicast
        self._sock: socket.socket = mc._socket
        if self._sock.family == socket.AF_INET:  # one channel, one group (docs/bench-bus.md)
            with contextlib.suppress(OSError):  # not Linux: the option does not exist
                self._sock.setsockopt(socket.IPPROTO_IP, _IP_MULTICAST_ALL, 0)
        self._lean = bool(getattr(mc, "timestamp_nanosecond", False))
        self._bufsize = int(mc.max_buffer)
        self._ancsize = int(getattr(mc, "received_ancillary_buffer_size", 0))
        self._stamp = struct.Struct(getattr(mc, "received_timestamp_struct", "@ll"))
        self.kernel_filter = False
        """True while a BPF program filters this socket's datagrams by ID in the kernel."""
        self.user_dropped = 0
        """Datagrams the receive path unpacked and then dropped (the kernel filter's misses)."""
        self._apply_filters(self._filters)

    def _apply_filters(self, filters: CanFilters | None) -> None:
        ids = exact_ids(filters) if filters else None
        self._ids, self._general = ids, bool(filters) and ids is None
        sock = getattr(getattr(self, "_multicast", None), "_socket", None)
        if not isinstance(sock, socket.socket):
            return  # during BusABC.__init__: applied again once the socket exists
        std = None if ids is None or any(ext for _, ext in ids) else frozenset(i for i, _ in ids)
        self.kernel_filter = std is not None and _attach(sock, bpf_program(std))
        if std is None:
            _attach(sock, None)

    def _read(self, timeout: float | None) -> tuple[bytes, Any] | None:
        """One datagram and its ancillary data, or None after ``timeout`` s."""
        try:
            raw, anc, _flags, _addr = self._sock.recvmsg(
                self._bufsize, self._ancsize, socket.MSG_DONTWAIT
            )
            return raw, anc
        except BlockingIOError:
            pass
        except OSError as exc:
            raise can.CanOperationError(f"failed to receive via socket: {exc}") from exc
        try:
            ready, _, _ = select.select([self._sock], [], [], timeout)
        except OSError as exc:
            raise can.CanOperationError(f"Failed to wait for IP/UDP socket: {exc}") from exc
        if not ready:
            return None
        try:
            raw, anc, _flags, _addr = self._sock.recvmsg(self._bufsize, self._ancsize)
        except OSError as exc:
            raise can.CanOperationError(f"failed to receive via socket: {exc}") from exc
        return raw, anc

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        if not self._lean:
            return super()._recv_internal(timeout)
        end = None if timeout is None else time.monotonic() + timeout
        while True:
            left = None if end is None else max(0.0, end - time.monotonic())
            got = self._read(left)
            if got is None:
                return None, True
            raw, anc = got
            try:
                fields = msgpack.unpackb(raw, raw=False)
                key = (fields["arbitration_id"], fields["is_extended_id"])
            except Exception as exc:
                raise can.CanOperationError("could not unpack received message") from exc
            if self._ids is not None and key not in self._ids:
                self.user_dropped += 1
                if end is not None and time.monotonic() >= end:
                    return None, True
                continue
            fields["timestamp"] = self._timestamp(anc)
            try:
                msg = can.Message(check=True, **fields)
            except Exception as exc:
                raise can.CanOperationError("could not unpack received message") from exc
            if self._general and not self._matches_filters(msg):
                continue
            return msg, True

    def _timestamp(self, anc: list[tuple[int, int, bytes]]) -> float:
        for level, kind, data in anc:
            if level == socket.SOL_SOCKET and kind == _SO_TIMESTAMPNS:
                sec, nsec = self._stamp.unpack(data[: self._stamp.size])
                return float(sec + nsec * 1e-9)
        return time.time()
