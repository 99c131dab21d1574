"""Bit-flip corruption that the bench's CRC8 is certain to detect.

The E2E CRC (:func:`hilbench.bus.e2e.e2e_crc`) is affine in the payload: for a frame of
``n`` bytes whose CRC is byte ``c`` and an error pattern ``e`` (XORed onto the frame),

    crc(m ^ e) = crc(m) ^ L(e without byte c),

with ``L`` the same CRC with initial value 0 and no final XOR (the data id bytes carry no
error, and leading zero bytes do not change a CRC that starts from 0).  The receiver misses
the error exactly when ``L(e without byte c) == e[c]``, whatever the frame's content.
CRC-8/SAE-J1850 (0x1D) detects every pattern of 1 or 2 flipped bits in a 12-byte frame (and
every burst of up to 8 bits); 587 of the 142880 3-bit patterns (0.41 %) escape it, and 4 or
more random flips escape with a chance of about 2^-8 (all counted in tests/faults).
:func:`draw_flips` redraws such a pattern, so every frame the gateway corrupts is rejected
by the SBW -- the fault is "corrupted on the wire, caught by E2E", never silent corruption.
"""

from __future__ import annotations

import numpy as np

from hilbench.bus.e2e import CRC8_SAE_J1850_XOR_OUT, crc8_sae_j1850
from hilbench.errors import ConfigError

__all__ = ["MAX_REDRAWS", "apply_flips", "crc_detects", "draw_flips", "error_pattern"]

MAX_REDRAWS = 64
"""Redraws of an undetectable pattern before giving up (each escapes with p ~ 2^-8)."""


def error_pattern(n_bytes: int, flips: tuple[int, ...]) -> bytes:
    """The XOR pattern of ``flips`` (bit i: byte i // 8, bit i % 8, LSB first)."""
    e = bytearray(n_bytes)
    for i in flips:
        e[i // 8] ^= 1 << (i % 8)
    return bytes(e)


def crc_detects(n_bytes: int, crc_byte: int, flips: tuple[int, ...]) -> bool:
    """True if a frame with ``flips`` applied fails its CRC check (for any frame content)."""
    e = error_pattern(n_bytes, flips)
    linear = crc8_sae_j1850(e[:crc_byte] + e[crc_byte + 1 :], init=0) ^ CRC8_SAE_J1850_XOR_OUT
    return linear != e[crc_byte]


def draw_flips(rng: np.random.Generator, n_bytes: int, crc_byte: int, bits: int) -> tuple[int, ...]:
    """``bits`` distinct bit positions in ``n_bytes`` bytes, sorted, that the CRC detects."""
    total = 8 * n_bytes
    if not 1 <= bits <= total:
        raise ConfigError(f"faults.corrupt.bits: expected 1..{total}, got {bits}")
    for _ in range(MAX_REDRAWS):
        flips = tuple(sorted(int(i) for i in rng.choice(total, size=bits, replace=False)))
        if crc_detects(n_bytes, crc_byte, flips):
            return flips
    raise ConfigError(f"faults.corrupt: no CRC-detectable {bits}-bit pattern found")


def apply_flips(data: bytes, flips: tuple[int, ...]) -> bytes:
    """``data`` with the bits ``flips`` inverted."""
    e = error_pattern(len(data), flips)
    return bytes(a ^ b for a, b in zip(data, e, strict=True))
