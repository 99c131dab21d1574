"""End-to-end protection of bench frames: CRC8 and a 4-bit alive counter.

The profile (modelled on AUTOSAR E2E profile 1, not claimed bit-compatible with it):

* **CRC**: CRC-8/SAE-J1850 -- polynomial 0x1D (x^8 + x^4 + x^3 + x^2 + 1), initial value 0xFF,
  no reflection, final XOR 0xFF; check value ``crc8(b"123456789") == 0x4B``. It is the
  ``Crc_CalculateCRC8`` of the AUTOSAR CRC library. The CRC of a frame is computed over the
  16-bit data id of the message (low byte, then high byte) followed by every payload byte
  except the CRC byte itself, reserved bits included (they are 0).
* **Alive counter**: 4 bits, +1 per frame sent, 15 wraps to 0. A receiver computes
  ``delta = (new - previous) mod 16``: 1 is a good frame, 0 a repeated frame, 2..15 means
  ``delta - 1`` frames were lost (or the frame came out of order).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from hilbench.errors import ConfigError

__all__ = [
    "COUNTER_MODULO",
    "CRC8_SAE_J1850_INIT",
    "CRC8_SAE_J1850_POLY",
    "CRC8_SAE_J1850_XOR_OUT",
    "CounterTracker",
    "E2EStatus",
    "counter_delta",
    "crc8_sae_j1850",
    "e2e_crc",
]

CRC8_SAE_J1850_POLY = 0x1D
CRC8_SAE_J1850_INIT = 0xFF
CRC8_SAE_J1850_XOR_OUT = 0xFF
COUNTER_MODULO = 16


def _make_table(poly: int) -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = ((crc << 1) ^ poly) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        table.append(crc)
    return tuple(table)


_TABLE = _make_table(CRC8_SAE_J1850_POLY)


def crc8_sae_j1850(data: Iterable[int], init: int = CRC8_SAE_J1850_INIT) -> int:
    """CRC-8/SAE-J1850 of ``data`` (table-driven, MSB first).

    ``init`` is the register start value *before* the final XOR is undone, so chaining is
    ``crc8_sae_j1850(b, init=crc8_sae_j1850(a) ^ 0xFF) == crc8_sae_j1850(a + b)``.
    """
    crc = init & 0xFF
    for byte in data:
        crc = _TABLE[crc ^ (byte & 0xFF)]
    return crc ^ CRC8_SAE_J1850_XOR_OUT


def e2e_crc(data_id: int, payload_without_crc: bytes) -> int:
    """The frame CRC of the bench profile: CRC8 over ``data_id`` (LE, 2 bytes) + payload."""
    return crc8_sae_j1850(bytes((data_id & 0xFF, (data_id >> 8) & 0xFF)) + payload_without_crc)


def counter_delta(new: int, previous: int) -> int:
    """``(new - previous) mod 16``: 1 for the next frame, 0 for a repeat, k > 1 for k-1 lost."""
    return (new - previous) % COUNTER_MODULO


@dataclass(frozen=True, slots=True)
class E2EStatus:
    """What a receiver learnt from a frame's CRC and alive counter.

    ``counter_delta`` is ``None`` for the first frame of that message seen by this receiver
    (nothing to compare with).  ``counter_ok`` is true when the delta lies in
    ``1..max_delta`` (``max_delta`` is the receiver's tolerance, 1 by default).
    """

    crc_ok: bool
    counter: int
    counter_delta: int | None
    counter_ok: bool

    @property
    def ok(self) -> bool:
        """CRC good and counter acceptable (the first frame counts as acceptable)."""
        return self.crc_ok and self.counter_ok


class CounterTracker:
    """Receive-side alive-counter state, one previous value per message name.

    Frames whose CRC is bad do not update the state (their counter is untrustworthy).
    """

    def __init__(self, max_delta: int = 1) -> None:
        if not 1 <= max_delta < COUNTER_MODULO:
            raise ConfigError(f"max_delta must be in 1..{COUNTER_MODULO - 1}, got {max_delta}")
        self.max_delta = max_delta
        self._last: dict[str, int] = {}

    def check(self, name: str, counter: int, crc_ok: bool) -> E2EStatus:
        """Judge one received frame of message ``name``; update the state if its CRC is good."""
        previous = self._last.get(name)
        delta = None if previous is None else counter_delta(counter, previous)
        counter_ok = delta is None or 1 <= delta <= self.max_delta
        if crc_ok:
            self._last[name] = counter
        return E2EStatus(crc_ok=crc_ok, counter=counter, counter_delta=delta, counter_ok=counter_ok)

    def reset(self, name: str | None = None) -> None:
        """Forget the previous counter of ``name`` (or of every message)."""
        if name is None:
            self._last.clear()
        else:
            self._last.pop(name, None)
