"""hilbench.bus.packing equals cantools: the same bytes for the same values, the same values
(and types) for the same bytes, on every message of the bench DBC and on DBCs the bench did
not write (signed, scaled, offset, odd bit positions); it declines what it does not cover."""

from __future__ import annotations

import random
from pathlib import Path
from typing import Any

import cantools
import pytest
from cantools.database.can import Database
from cantools.database.can import Message as DbcMessage

from hilbench.bus.codec import DEFAULT_DBC
from hilbench.bus.packing import packer_for

_FOREIGN = """VERSION ""
BU_: A
BO_ 256 Mixed: 8 A
 SG_ S3 : 0|3@1- (1,0) [-4|3] "" A
 SG_ U13 : 3|13@1+ (0.5,-100) [-100|4000] "" A
 SG_ S17 : 16|17@1- (0.001,2.5) [-63|68] "" A
 SG_ U1 : 33|1@1+ (1,0) [0|1] "" A
 SG_ I30 : 34|30@1+ (3,7) [7|3221225476] "" A
BO_ 257 Full64: 8 A
 SG_ W : 0|64@1+ (1,0) [0|18446744073709551615] "" A
BO_ 258 Choices: 2 A
 SG_ Mode : 0|4@1+ (1,0) [0|15] "" A
 SG_ Level : 4|12@1- (0.25,0) [-512|511.75] "" A
BO_ 259 Motorola: 8 A
 SG_ M : 7|16@0+ (1,0) [0|65535] "" A
BO_ 260 Floaty: 8 A
 SG_ F : 0|32@1- (1,0) [0|0] "" A
VAL_ 258 Mode 0 "OFF" 1 "ON" 2 "AUTO" ;
SIG_VALTYPE_ 260 F : 1;
"""


def _foreign(tmp_path: Path) -> Database:
    path = tmp_path / "foreign.dbc"
    path.write_text(_FOREIGN, encoding="utf-8")
    db = cantools.database.load_file(str(path), strict=True)
    assert isinstance(db, Database)
    return db


def _raw_cases(msg: DbcMessage, rng: random.Random) -> list[dict[str, int]]:
    """Raw values per signal: both ends of the bits, zero, one, random ones."""
    cases = []
    for pick in ("lo", "hi", "zero", "one", *["rand"] * 40):
        raw = {}
        for s in msg.signals:
            n = s.length
            lo, hi = (-(1 << (n - 1)), (1 << (n - 1)) - 1) if s.is_signed else (0, (1 << n) - 1)
            raw[s.name] = {
                "lo": lo,
                "hi": hi,
                "zero": 0,
                "one": min(1, hi),
            }.get(pick, rng.randint(lo, hi))
        cases.append(raw)
    return cases


def _check_message(msg: DbcMessage, rng: random.Random) -> int:
    packer = packer_for(msg)
    assert packer is not None, msg.name
    n = 0
    for raw in _raw_cases(msg, rng):
        data = bytes(msg.encode(raw, scaling=False, padding=False, strict=False))
        want = msg.decode_simple(data, decode_choices=False, scaling=True)
        got = packer.unpack(data)
        assert got == want, msg.name
        assert [type(v) for v in got.values()] == [type(v) for v in want.values()], msg.name
        assert list(got) == list(want)
        # scaled values back to bytes: the same bytes as cantools packs them
        ref = bytes(msg.encode(want, scaling=True, padding=False, strict=False))
        assert packer.pack(want) == ref, msg.name
        n += 1
    # random payloads (every bit pattern decodes)
    for _ in range(40):
        data = rng.randbytes(msg.length)
        want = msg.decode_simple(data, decode_choices=False, scaling=True)
        assert packer.unpack(data) == want, msg.name
    return n


@pytest.mark.parametrize("seed", [1, 2])
def test_every_bench_message_packs_and_unpacks_as_cantools(seed: int) -> None:
    db = cantools.database.load_file(str(DEFAULT_DBC), strict=True)
    assert isinstance(db, Database)
    rng = random.Random(seed)
    covered = [m for m in db.messages if packer_for(m) is not None]
    assert len(covered) == len(db.messages)  # the bench's DBC is all Intel integers
    assert sum(_check_message(m, rng) for m in covered) > 500


def test_foreign_intel_messages_pack_as_cantools(tmp_path: Path) -> None:
    db = _foreign(tmp_path)
    rng = random.Random(7)
    for name in ("Mixed", "Full64", "Choices"):
        _check_message(db.get_message_by_name(name), rng)


def test_what_it_does_not_cover_is_left_to_cantools(tmp_path: Path) -> None:
    db = _foreign(tmp_path)
    assert packer_for(db.get_message_by_name("Motorola")) is None
    assert packer_for(db.get_message_by_name("Floaty")) is None


def test_a_raw_value_outside_its_bits_is_declined(tmp_path: Path) -> None:
    db = _foreign(tmp_path)
    packer = packer_for(db.get_message_by_name("Choices"))
    assert packer is not None
    ok: dict[str, Any] = {"Mode": 2, "Level": -1.5}
    assert packer.pack(ok) == bytes(
        db.get_message_by_name("Choices").encode(ok, scaling=True, padding=False, strict=False)
    )
    assert packer.pack({"Mode": 16, "Level": 0.0}) is None  # 4 bits: 0..15
    assert packer.pack({"Mode": 0, "Level": 512.0}) is None  # raw 2048 > 2047
    assert packer.pack({"Mode": 0, "Level": -512.25}) is None  # raw -2049 < -2048
