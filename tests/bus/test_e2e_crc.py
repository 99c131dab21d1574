"""CRC8 SAE J1850 known answers, single-bit error detection, alive-counter judgement."""

from __future__ import annotations

import pytest

from hilbench.bus import CounterTracker, counter_delta, crc8_sae_j1850, e2e_crc
from hilbench.errors import ConfigError

# CRC catalogue check value, and the CRC8 (SAE J1850) examples of the AUTOSAR CRC library
# specification (Crc_CalculateCRC8).
VECTORS = [
    (b"123456789", 0x4B),
    (bytes.fromhex("00000000"), 0x59),
    (bytes.fromhex("F20183"), 0x37),
    (bytes.fromhex("0FAA0055"), 0x79),
    (bytes.fromhex("00FF5511"), 0xB8),
    (bytes.fromhex("332255AABBCCDDEEFF"), 0xCB),
    (bytes.fromhex("926B55"), 0x8C),
    (bytes.fromhex("FFFFFFFF"), 0x74),
]


@pytest.mark.parametrize(("data", "crc"), VECTORS)
def test_known_answers(data: bytes, crc: int) -> None:
    assert crc8_sae_j1850(data) == crc


def test_chaining() -> None:
    a, b = b"1234", b"56789"
    assert crc8_sae_j1850(b, init=crc8_sae_j1850(a) ^ 0xFF) == 0x4B


def test_data_id_enters_the_crc() -> None:
    payload = bytes(range(7))
    assert e2e_crc(0x00A0, payload) == crc8_sae_j1850(b"\xa0\x00" + payload)
    assert e2e_crc(0x00A0, payload) != e2e_crc(0x00A1, payload)


def test_every_single_bit_flip_is_detected() -> None:
    payload = bytes.fromhex("A0860100010080841E0000")
    good = e2e_crc(0xA0, payload)
    for i in range(len(payload) * 8):
        flipped = bytearray(payload)
        flipped[i // 8] ^= 1 << (i % 8)
        assert e2e_crc(0xA0, bytes(flipped)) != good, i


def test_counter_delta_wraps() -> None:
    assert counter_delta(0, 15) == 1
    assert counter_delta(3, 3) == 0
    assert counter_delta(1, 14) == 3


def test_tracker_ignores_bad_crc_frames_and_tolerates_max_delta() -> None:
    t = CounterTracker(max_delta=2)
    assert t.check("M", 5, True).counter_delta is None
    bad = t.check("M", 9, False)
    assert not bad.crc_ok and not bad.ok
    assert t.check("M", 7, True).counter_delta == 2  # relative to 5: the bad frame is ignored
    assert not t.check("M", 10, True).counter_ok
    assert t.check("N", 0, True).counter_delta is None  # per message
    t.reset("M")
    assert t.check("M", 3, True).counter_delta is None


@pytest.mark.parametrize("bad", [0, 16])
def test_tracker_rejects_bad_tolerance(bad: int) -> None:
    with pytest.raises(ConfigError):
        CounterTracker(max_delta=bad)
