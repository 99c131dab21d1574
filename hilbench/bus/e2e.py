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

:class:`CounterTracker` is the codec's plain verdict (delta against the previous frame with a
good CRC).  :class:`CounterGuard` is what a receiving node decides with: it accepts a frame
or not, and only accepted frames move its reference, so a stray frame cannot shift the
sequence of the genuine ones (see :class:`E2EVerdict` and docs/can.md).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from enum import Enum

from hilbench.errors import ConfigError

__all__ = [
    "COUNTER_MODULO",
    "CRC8_SAE_J1850_INIT",
    "CRC8_SAE_J1850_POLY",
    "CRC8_SAE_J1850_XOR_OUT",
    "CounterGuard",
    "CounterTracker",
    "E2EStatus",
    "E2EVerdict",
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


class E2EVerdict(Enum):
    """A receiver's decision on one frame of a protected stream (AUTOSAR profile 1 names).

    Accepted: ``OK`` (the counter moved forward by 1..window: ``delta - 1`` frames lost or
    still in flight), ``INITIAL`` (the first frame), ``LATE`` (a frame at most ``late``
    behind the newest accepted one and not seen yet: it was overtaken, e.g. by a shorter
    gateway delay), ``RESYNC`` (the second of two consecutive frames after a jump: the
    reference restarts there).  Rejected: ``BAD_CRC``, ``REPEATED`` (a counter already
    accepted: a duplicate), ``WRONG_SEQUENCE`` (a jump no window explains).
    """

    OK = "ok"
    INITIAL = "initial"
    LATE = "late"
    RESYNC = "resync"
    BAD_CRC = "bad-crc"
    REPEATED = "repeated"
    WRONG_SEQUENCE = "wrong-sequence"

    @property
    def accepted(self) -> bool:
        """True for the verdicts under which the frame's data may be used."""
        return self in (E2EVerdict.OK, E2EVerdict.INITIAL, E2EVerdict.LATE, E2EVerdict.RESYNC)


class CounterGuard:
    """Receive-side acceptance of one message stream by its CRC and alive counter.

    With ``delta = (counter - ref) mod 16`` against the newest accepted counter ``ref``:
    ``1 <= delta <= window`` is OK; ``delta >= 16 - late`` is LATE (once per counter);
    ``delta == 0`` or a counter accepted recently is REPEATED; anything else is
    WRONG_SEQUENCE, and a second frame right after it (``delta`` 1 from the rejected one)
    is RESYNC.  Only :meth:`update` (or :meth:`judge`) changes the state, and a frame with a
    bad CRC never does.  ``window + late`` must stay below 16 so that a repeat is
    recognisable.
    """

    def __init__(self, window: int = 1, late: int = 0) -> None:
        if not 1 <= window < COUNTER_MODULO:
            raise ConfigError(f"counter window must be in 1..15, got {window}")
        if not 0 <= late < COUNTER_MODULO - window:
            raise ConfigError(f"late window must be in 0..{15 - window}, got {late}")
        self.window = window
        self.late = late
        self._ref: int | None = None
        self._recent: set[int] = set()
        self._candidate: int | None = None

    def check(self, counter: int, crc_ok: bool) -> E2EVerdict:
        """The verdict on a frame with alive counter ``counter`` (no state change)."""
        if not crc_ok:
            return E2EVerdict.BAD_CRC
        c = counter % COUNTER_MODULO
        if self._ref is None:
            return E2EVerdict.INITIAL
        delta = counter_delta(c, self._ref)
        if delta == 0 or c in self._recent:
            return E2EVerdict.REPEATED
        if delta <= self.window:
            return E2EVerdict.OK
        if delta >= COUNTER_MODULO - self.late:
            return E2EVerdict.LATE
        if self._candidate is not None and counter_delta(c, self._candidate) == 1:
            return E2EVerdict.RESYNC
        return E2EVerdict.WRONG_SEQUENCE

    def update(self, counter: int, verdict: E2EVerdict) -> None:
        """Take ``verdict`` (from :meth:`check` of this ``counter``) into the state."""
        c = counter % COUNTER_MODULO
        if verdict in (E2EVerdict.OK, E2EVerdict.INITIAL, E2EVerdict.RESYNC):
            if verdict is not E2EVerdict.OK:
                self._recent.clear()
            self._ref = c
            self._candidate = None
        elif verdict is E2EVerdict.LATE:
            pass
        elif verdict is E2EVerdict.WRONG_SEQUENCE:
            self._candidate = c
            return
        else:
            return
        if self.late == 0:  # no LATE verdicts: the only recent counter is the reference c
            self._recent = {c}
            return
        ref = c if self._ref is None else self._ref
        self._recent = {x for x in (*self._recent, c) if counter_delta(ref, x) <= self.late}

    def judge(self, counter: int, crc_ok: bool) -> E2EVerdict:
        """:meth:`check` then :meth:`update`: the verdict, state updated."""
        verdict = self.check(counter, crc_ok)
        self.update(counter, verdict)
        return verdict

    def reset(self) -> None:
        """Forget everything (the next frame is INITIAL)."""
        self._ref = None
        self._recent.clear()
        self._candidate = None
