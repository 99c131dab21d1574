"""The codec's one-pass encode equals cantools' strict two-pass encode, byte for byte;
its own strict range rule refuses what cantools' would; ``classify`` matches ``decode``."""

from __future__ import annotations

import random
from pathlib import Path
from typing import Any

import can
import pytest

from hilbench.bus import Codec, VehStamp
from hilbench.bus.codec import DEFAULT_DBC
from hilbench.bus.e2e import e2e_crc
from hilbench.bus.messages import BusMessage, E2EMessage, FieldKind
from hilbench.bus.wrap import s_to_wire_us
from hilbench.errors import BusError
from tests.helpers import random_messages


def _reference(codec: Codec, msg: BusMessage, alive: int) -> bytes:
    """What the codec produced before the fast path: strict cantools, CRC by a second pack."""
    m = codec.database.get_message_by_name(msg.frame_name())
    values: dict[str, Any] = {}
    for spec in msg.FIELDS:
        sig = m.get_signal_by_name(spec.signal)
        v = getattr(msg, spec.attr)
        if spec.kind is FieldKind.STAMP:
            v = s_to_wire_us(v)
        elif spec.kind is FieldKind.WRAP:
            v = v % (1 << sig.length)
        elif spec.kind is FieldKind.SAT:
            assert sig.maximum is not None
            v = min(v, int(sig.maximum))
        elif spec.kind is FieldKind.DURATION:
            v = round(v * 1e6)
        elif spec.kind in (FieldKind.BOOL, FieldKind.ENUM):
            v = int(v)
        values[spec.signal] = v
    values["AliveCounter"], values["CRC"] = alive, 0
    data = m.encode(values, strict=True)
    crc_byte = m.get_signal_by_name("CRC").start // 8
    assert m.dbc is not None
    data_id = int(m.dbc.attributes["E2EDataId"].value)
    values["CRC"] = e2e_crc(data_id, data[:crc_byte] + data[crc_byte + 1 :])
    return bytes(m.encode(values, strict=True))


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_one_pass_encode_is_byte_identical_to_strict_two_pass(seed: int) -> None:
    codec = Codec()
    for msg in random_messages(random.Random(seed)) * 3:
        assert isinstance(msg, E2EMessage)
        alive = random.Random(seed).randrange(16)
        frame = codec.encode(msg.__class__(**{**_fields(msg), "alive": alive}))
        assert bytes(frame.data) == _reference(codec, msg, alive), msg.frame_name()


def _fields(msg: BusMessage) -> dict[str, Any]:
    return {spec.attr: getattr(msg, spec.attr) for spec in msg.FIELDS} | (
        {"node": msg.node} if hasattr(msg, "node") else {}
    )


def test_own_strict_rule_refuses_what_cantools_strict_refuses(tmp_path: Path) -> None:
    # a DBC whose SampleTime range is narrower than the 32-bit wire stamp: the field check
    # (which wraps stamps) passes, the strict rule of the signal must still refuse
    text = DEFAULT_DBC.read_text(encoding="utf-8")
    narrow = text.replace(
        'SG_ SampleTime : 0|32@1+ (1,0) [0|4294967295] "us"',
        'SG_ SampleTime : 0|32@1+ (1,0) [0|1000000] "us"',
    )
    assert narrow != text
    path = tmp_path / "narrow.dbc"
    path.write_text(narrow, encoding="utf-8")
    codec = Codec(path)
    codec.encode(VehStamp(0.5, 0.0))
    with pytest.raises(BusError, match=r"^VEH_Stamp: cannot encode: signal SampleTime"):
        codec.encode(VehStamp(2.0, 0.0))
    m = codec.database.get_message_by_name("VEH_Stamp")
    with pytest.raises(Exception, match="SampleTime"):
        m.encode({"SampleTime": 2_000_000, "Ay": 0.0, "AliveCounter": 0, "CRC": 0}, strict=True)


def test_classify_agrees_with_decode() -> None:
    codec = Codec()
    frames = [codec.encode(m) for m in random_messages(random.Random(5))]
    frames += [
        can.Message(arbitration_id=0x7FF, is_extended_id=False, data=b""),
        can.Message(arbitration_id=0x0A0, is_extended_id=True, data=b"\0" * 8),
        can.Message(is_error_frame=True),
    ]
    for f in frames:
        msg = Codec().decode(f)
        assert codec.classify(f) == (None if msg is None else msg.frame_name())
    short = can.Message(arbitration_id=0x060, is_extended_id=False, data=b"\0\0\0")
    with pytest.raises(BusError, match="CLK_Tick: expected 6 data bytes, got 3"):
        codec.classify(short)
