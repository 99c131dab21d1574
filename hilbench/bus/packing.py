"""Bit packing of a DBC message's little-endian integer signals, without cantools' generic path.

A lockstep period encodes and decodes ~16 frames in every node, and cantools spends most of
each call in its general machinery (per-signal dictionaries, format objects for both byte
orders, bitstruct over a reversed copy), not in the bits (docs/benchmarks.md, "Session 8").
:class:`Packer` does the same for the messages where it is simple: every signal little-endian
(Intel), an integer raw value, no multiplexing, no container.  The frame is one Python int
(``int.from_bytes(data, "little")``: bit i of the int is bit i of the CAN payload as the DBC
numbers little-endian bits), a signal is ``(word >> start) & mask``, two's complement when
signed.  The scaling is cantools' own (each signal's ``conversion.numeric_scaled_to_raw`` and
``raw_to_scaled``), so the values are the same objects of the same types.

:meth:`Packer.pack` equals ``Message.encode(values, scaling=True, padding=False,
strict=False)`` byte for byte and :meth:`Packer.unpack` equals ``Message.decode_simple(data,
decode_choices=False, scaling=True)`` value for value and type for type
(tests/bus/test_packing.py, every message of the DBC on random and extreme values).  Where the
two could differ, the packer declines: :func:`packer_for` returns None for a message it does
not cover, and :meth:`Packer.pack` returns None for a raw value that does not fit its bits (the
caller then lets cantools pack, and raise, as before).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from cantools.database.can.message import Message as DbcMessage

__all__ = ["Packer", "packer_for"]


@dataclass(frozen=True, slots=True)
class _Signal:
    name: str
    start: int
    mask: int  # (1 << length) - 1
    sign: int  # 1 << (length - 1) for a signed signal, 0 for an unsigned one
    lo: int  # raw range that fits the bits
    hi: int
    to_raw: Callable[[Any], Any]
    to_scaled: Callable[[Any, bool], Any]


class Packer:
    """Pack and unpack one message (see the module docstring for what it covers)."""

    __slots__ = ("length", "signals")

    def __init__(self, length: int, signals: tuple[_Signal, ...]) -> None:
        self.length = length
        self.signals = signals

    def pack(self, values: Mapping[str, Any]) -> bytes | None:
        """The payload of ``values`` (scaled, one per signal); None if a raw value does not
        fit its signal's bits (cantools decides then)."""
        word = 0
        for s in self.signals:
            raw = s.to_raw(values[s.name])
            if type(raw) is not int or raw < s.lo or raw > s.hi:
                return None
            word |= (raw & s.mask) << s.start
        return word.to_bytes(self.length, "little")

    def unpack(self, data: bytes) -> dict[str, Any]:
        """The scaled value of every signal of the payload ``data`` (of the message's length)."""
        word = int.from_bytes(data, "little")
        out: dict[str, Any] = {}
        for s in self.signals:
            raw = (word >> s.start) & s.mask
            if raw & s.sign:
                raw -= s.mask + 1
            out[s.name] = s.to_scaled(raw, False)
        return out


def packer_for(message: DbcMessage) -> Packer | None:
    """A :class:`Packer` of ``message``, or None where it would not be cantools' equal
    (a big-endian or float signal, multiplexing, a container, a signal past the payload)."""
    if message.is_container or message.is_multiplexed():
        return None
    bits = 8 * message.length
    signals = []
    for sig in message.signals:
        conv = sig.conversion
        if sig.byte_order != "little_endian" or conv.is_float or sig.length < 1:
            return None
        if sig.start < 0 or sig.start + sig.length > bits:
            return None
        n = sig.length
        if sig.is_signed:
            lo, hi, sign = -(1 << (n - 1)), (1 << (n - 1)) - 1, 1 << (n - 1)
        else:
            lo, hi, sign = 0, (1 << n) - 1, 0
        signals.append(
            _Signal(
                name=sig.name,
                start=sig.start,
                mask=(1 << n) - 1,
                sign=sign,
                lo=lo,
                hi=hi,
                to_raw=conv.numeric_scaled_to_raw,
                to_scaled=conv.raw_to_scaled,
            )
        )
    return Packer(message.length, tuple(signals))
