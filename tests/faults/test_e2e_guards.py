"""E2E building blocks: the receive guard, CRC-detectable corruption, decoding garbage."""

from __future__ import annotations

import itertools
import random

import can
import numpy as np
import pytest

from hilbench.bus import Codec, CounterGuard, E2EVerdict, VcuTargetAngle
from hilbench.errors import BusError, ConfigError
from hilbench.faults import apply_flips, crc_detects, draw_flips

from .conftest import FaultTable

V = E2EVerdict


def test_guard_accepts_the_sequence_and_lost_frames_within_the_window() -> None:
    g = CounterGuard(window=3)
    verdicts = [g.judge(c % 16, True) for c in range(40)]
    assert verdicts[0] is V.INITIAL and set(verdicts[1:]) == {V.OK}
    assert g.judge(41 % 16, True) is V.OK  # one lost (40): delta 2
    assert g.judge(44 % 16, True) is V.OK  # two lost: delta 3


def test_guard_rejects_repeats_bad_crc_and_jumps_then_resyncs() -> None:
    g = CounterGuard(window=2)
    assert g.judge(5, True) is V.INITIAL
    assert g.judge(5, True) is V.REPEATED
    assert g.judge(6, False) is V.BAD_CRC
    assert g.judge(6, True) is V.OK  # the bad CRC did not move the guard
    assert g.judge(12, True) is V.WRONG_SEQUENCE
    assert g.judge(13, True) is V.RESYNC  # a second consecutive frame: the new sequence
    assert g.judge(14, True) is V.OK


def test_a_stray_frame_cannot_shift_the_genuine_sequence() -> None:
    g = CounterGuard(window=1)
    for c in range(5):
        g.judge(c, True)
    assert g.judge(11, True) is V.WRONG_SEQUENCE  # forged, CRC good by chance
    assert g.judge(5, True) is V.OK  # the genuine next frame still passes
    assert g.check(6, True) is V.OK and g.check(12, True) is V.WRONG_SEQUENCE


def test_late_frames_are_accepted_once() -> None:
    g = CounterGuard(window=4, late=4)
    for c in (0, 1, 4):  # 2 and 3 overtaken by 4
        assert g.judge(c, True).accepted
    assert g.judge(3, True) is V.LATE
    assert g.judge(2, True) is V.LATE
    assert g.judge(3, True) is V.REPEATED  # a duplicate of a late frame
    assert g.judge(4, True) is V.REPEATED


def test_guard_windows_are_validated() -> None:
    with pytest.raises(ConfigError):
        CounterGuard(window=0)
    with pytest.raises(ConfigError):
        CounterGuard(window=8, late=8)


def test_one_and_two_bit_flips_are_always_detected_three_not(fault_table: FaultTable) -> None:
    """CRC-8/SAE-J1850 over a 12-byte frame has Hamming distance 3 (exhaustive): every 1- and
    2-bit pattern is detected, 587 of the 142880 3-bit patterns are not (hence the redraw)."""
    n = 0
    for bits in (1, 2):
        for flips in itertools.combinations(range(96), bits):
            assert crc_detects(12, 11, flips), flips
            n += 1
    escapes = sum(not crc_detects(12, 11, f) for f in itertools.combinations(range(96), 3))
    assert escapes == 587
    fault_table.record("corrupt", f"all {n} patterns of 1-2 flipped bits", "every one detected")


def test_detection_rule_matches_the_codec() -> None:
    """crc_detects (content-independent) agrees with decoding real corrupted frames."""
    rng = random.Random(5)
    tx, rx = Codec(), Codec()
    seen_escape = False
    for k in range(4000):
        frame = tx.encode(VcuTargetAngle(k, rng.uniform(-0.5, 0.5), 0.02 * k))
        flips = tuple(sorted(rng.sample(range(96), rng.choice((4, 5, 6, 8)))))
        bad = can.Message(
            arbitration_id=frame.arbitration_id,
            is_fd=True,
            is_extended_id=False,
            data=apply_flips(bytes(frame.data), flips),
        )
        out = rx.decode(bad)
        assert isinstance(out, VcuTargetAngle) and out.e2e is not None
        assert out.e2e.crc_ok == (not crc_detects(12, 11, flips))
        seen_escape |= out.e2e.crc_ok
    assert seen_escape  # 4+ random flips do escape a CRC8 now and then: hence the redraw


def test_drawn_flips_are_always_detected() -> None:
    rng = np.random.Generator(np.random.PCG64(1))
    for bits in (1, 4, 6, 16, 32):
        for _ in range(300):
            flips = draw_flips(rng, 12, 11, bits)
            assert len(set(flips)) == bits and crc_detects(12, 11, flips)


def test_decoding_random_frames_never_raises_anything_but_bus_error() -> None:
    """What a fuzzer sends on our IDs decodes, or is refused with a BusError."""
    codec = Codec()
    ids = [m.frame_id for m in codec.database.messages]
    rng = random.Random(9)
    decoded = 0
    for _ in range(20000):
        ident = rng.choice(ids)
        n = rng.choice((*range(9), 12))
        frame = can.Message(
            arbitration_id=ident,
            is_extended_id=False,
            is_fd=n > 8,
            data=bytes(rng.randrange(256) for _ in range(n)),
        )
        try:
            msg = codec.decode(frame)
        except BusError:
            continue
        decoded += 1
        assert msg is not None
    assert decoded > 1000
