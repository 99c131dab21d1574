"""Wrap-around of bus timestamps and sequence numbers.

On the wire a timestamp is an unsigned 32-bit count of microseconds (it wraps every
2^32 us = 4294.967296 s, about 71.6 min) and a sequence number is an unsigned 16-bit count.
A receiver recovers the unbounded value from a reference it trusts (its own clock, the
previous sequence number): the unwrapped value is the one congruent to the wire value that
lies nearest the reference, i.e. within half a period of it.
"""

from __future__ import annotations

import math

from hilbench.errors import BusError

__all__ = [
    "SEQ_BITS",
    "STAMP_BITS",
    "STAMP_PERIOD_S",
    "s_to_wire_us",
    "unwrap",
    "unwrap_s",
    "unwrap_seq",
    "unwrap_us",
    "wire_us_to_s",
    "wrap_seq",
]

STAMP_BITS = 32
SEQ_BITS = 16
STAMP_PERIOD_S = 2**STAMP_BITS * 1e-6


def unwrap(value: int, reference: int, bits: int) -> int:
    """The integer congruent to ``value`` mod 2^bits nearest ``reference``.

    Ties (exactly half a period away) resolve to the earlier value.
    """
    period = 1 << bits
    half = period >> 1
    offset = (value - reference + half) % period - half
    return reference + offset


def unwrap_us(stamp: int, reference_us: int) -> int:
    """Unwrap a 32-bit microsecond stamp to the value nearest ``reference_us`` (us)."""
    return unwrap(stamp, reference_us, STAMP_BITS)


def unwrap_seq(seq: int, reference: int, bits: int = SEQ_BITS) -> int:
    """Unwrap a ``bits``-bit sequence number to the count nearest ``reference``."""
    return unwrap(seq, reference, bits)


def wrap_seq(seq: int, bits: int = SEQ_BITS) -> int:
    """The wire value of an unbounded sequence count (``seq >= 0``)."""
    if seq < 0:
        raise BusError(f"sequence number must be >= 0, got {seq}")
    return seq % (1 << bits)


def s_to_wire_us(t_s: float) -> int:
    """Seconds to the 32-bit wire stamp: ``round(t * 1e6) mod 2^32`` (any finite t)."""
    if not math.isfinite(t_s):
        raise BusError(f"timestamp must be finite, got {t_s}")
    return round(t_s * 1e6) % (1 << STAMP_BITS)


def wire_us_to_s(stamp_us: int) -> float:
    """Wire stamp (us) to seconds, still wrapped: in [0, 4294.967296)."""
    return stamp_us * 1e-6


def unwrap_s(stamp_s: float, reference_s: float) -> float:
    """Unwrap a decoded (wrapped) stamp in s to the value nearest ``reference_s`` (s).

    Exact to the microsecond: the stamp is rounded to whole microseconds first.
    """
    if not (math.isfinite(stamp_s) and math.isfinite(reference_s)):
        raise BusError(f"stamps must be finite, got {stamp_s} and {reference_s}")
    return unwrap_us(round(stamp_s * 1e6), round(reference_s * 1e6)) * 1e-6
