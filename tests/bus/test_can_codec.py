"""Codec: round trips within half a resolution, byte-identical forward, refusals, E2E."""

from __future__ import annotations

import math
import random
from dataclasses import fields, replace

import can
import pytest
from crccheck.crc import Crc8SaeJ1850  # type: ignore[import-untyped]

from hilbench.bus import (
    BusMessage,
    ClockAck,
    ClockTick,
    Codec,
    GwDiag,
    Heartbeat,
    NodeId,
    NodeState,
    SbwStatus,
    SbwStatusMailbox,
    SbwTargetAngle,
    TickPhase,
    VcuTargetAngle,
    VehLateral,
    VehPosition,
    VehStamp,
    VehSteering,
    VehVelocity,
)
from hilbench.bus.messages import E2EMessage, FieldKind
from hilbench.errors import BusError
from tests.helpers import random_messages


def _resolution(codec: Codec, msg: BusMessage, signal: str) -> float:
    sig = codec.database.get_message_by_name(msg.frame_name()).get_signal_by_name(signal)
    return float(sig.scale)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_every_message_round_trips_within_half_resolution(seed: int) -> None:
    tx, rx = Codec(), Codec()
    for msg in random_messages(random.Random(seed)):
        frame = tx.encode(msg)
        out = rx.decode(frame)
        assert type(out) is type(msg)
        for spec in msg.FIELDS:
            a, b = getattr(msg, spec.attr), getattr(out, spec.attr)
            if spec.kind is FieldKind.PHYS:
                half = _resolution(tx, msg, spec.signal) / 2
                assert abs(a - b) <= half * (1 + 1e-9), (msg.frame_name(), spec.signal, a, b)
            elif spec.kind in (FieldKind.STAMP, FieldKind.DURATION):
                assert abs(a - b) <= 0.5e-6 + 1e-9, (msg.frame_name(), spec.signal, a, b)
            else:
                assert a == b, (msg.frame_name(), spec.signal)
        if isinstance(out, E2EMessage):
            assert out.e2e is not None and out.e2e.ok


def test_decoded_messages_equal_their_source_when_on_grid() -> None:
    tx, rx = Codec(), Codec()
    msg = VcuTargetAngle(seq=7, angle=0.0123456, sent_s=1.5)
    out = rx.decode(tx.encode(msg))
    assert out == msg  # alive/e2e take no part in equality
    assert isinstance(out, VcuTargetAngle) and out.alive == 0


def test_golden_target_angle_bytes_and_independent_crc() -> None:
    frame = Codec().encode(VcuTargetAngle(seq=1, angle=0.01, sent_s=2.0))
    assert frame.arbitration_id == 0x0A0 and frame.is_fd and frame.bitrate_switch
    assert not frame.is_extended_id and frame.dlc == 12
    # angle 100000 (int32 LE), seq 1, stamp 2000000 us, alive 0, then CRC
    assert bytes(frame.data[:11]).hex() == "a0860100010080841e0000"
    expected_crc = Crc8SaeJ1850.calc(bytes([0xA0, 0x00]) + bytes(frame.data[:11]))
    assert frame.data[11] == expected_crc


def test_forward_is_byte_identical_and_decodes_as_sbw_target() -> None:
    vcu, gw, sbw = Codec(), Codec(), Codec()
    frames = [vcu.encode(VcuTargetAngle(k, 0.001 * k - 0.2, 0.02 * k)) for k in range(20)]
    for k, frame in enumerate(frames):
        fwd = gw.forward(frame)
        assert bytes(fwd.data) == bytes(frame.data)
        assert fwd.arbitration_id == gw.frame_id("SBW_TargetAngle") != frame.arbitration_id
        assert fwd.is_fd and fwd.bitrate_switch == frame.bitrate_switch
        out = sbw.decode(fwd)
        assert isinstance(out, SbwTargetAngle) and out.seq == k
        assert out.e2e is not None and out.e2e.ok


def test_forward_refuses_other_frames() -> None:
    codec = Codec()
    with pytest.raises(BusError, match="not a forwardable"):
        codec.forward(codec.encode(ClockTick(1)))


@pytest.mark.parametrize(
    ("msg", "signal"),
    [
        (VcuTargetAngle(1, 1.5, 0.0), "VCU_TargetAngle.TargetAngle"),
        (VcuTargetAngle(1, math.nan, 0.0), "VCU_TargetAngle.TargetAngle"),
        (VcuTargetAngle(1, 0.0, math.inf), "VCU_TargetAngle.SendTime"),
        (VcuTargetAngle(1, 0.0, math.nan), "VCU_TargetAngle.SendTime"),
        (VehPosition(2e4, 0.0), "VEH_Position.X"),
        (VehPosition(0.0, -900.0), "VEH_Position.Y"),
        (VehPosition(math.nan, 0.0), "VEH_Position.X"),
        (VehLateral(0.0, 9.0), "VEH_Lateral.YawRate"),
        (VehVelocity(-math.inf), "VEH_Velocity.Vx"),
        (VehSteering(0.9, 0.0), "VEH_Steering.Delta"),
        (VehStamp(0.0, 60.0), "VEH_Stamp.Ay"),
        (GwDiag(1, -0.001), "GW_Diag.Delay"),
        (GwDiag(1, 5000.0), "GW_Diag.Delay"),
        (VcuTargetAngle(-1, 0.0, 0.0), "VCU_TargetAngle.Seq"),
        (SbwStatus(0.0, 1, no_command=1), "SBW_Status.NoCommand"),  # type: ignore[arg-type]
        (VehStamp(0.0, "1"), "VEH_Stamp.Ay"),  # type: ignore[arg-type]
    ],
)
def test_out_of_range_nan_and_bad_types_raise_bus_error(msg: BusMessage, signal: str) -> None:
    with pytest.raises(BusError) as info:
        Codec().encode(msg)
    assert str(info.value).startswith(signal)


def test_explicit_alive_out_of_range_is_refused() -> None:
    with pytest.raises(BusError, match=r"^CLK_Tick\.AliveCounter"):
        Codec().encode(ClockTick(1, alive=16))


def test_wraps_on_encode() -> None:
    tx, rx = Codec(), Codec()
    out = rx.decode(tx.encode(VcuTargetAngle(65536 + 5, 0.0, 4294.967296 + 1.25)))
    assert isinstance(out, VcuTargetAngle)
    assert out.seq == 5 and out.sent_s == pytest.approx(1.25, abs=1e-9)
    tick = rx.decode(tx.encode(ClockTick(2**32 + 3)))
    assert isinstance(tick, ClockTick) and tick.tick == 3
    mailbox = rx.decode(tx.encode(SbwStatusMailbox(1, 0.0, overwritten=40)))
    assert isinstance(mailbox, SbwStatusMailbox) and mailbox.overwritten == 15


def test_alive_counter_counts_and_receiver_checks() -> None:
    tx, rx = Codec(), Codec()
    seen = []
    for k in range(20):
        out = rx.decode(tx.encode(ClockTick(k)))
        assert isinstance(out, ClockTick) and out.e2e is not None
        seen.append(out.alive)
        assert out.e2e.counter_ok and out.e2e.crc_ok
        assert out.e2e.counter_delta == (None if k == 0 else 1)
    assert seen == [k % 16 for k in range(20)]
    tx.encode(ClockTick(20))  # lost on the way
    out = rx.decode(tx.encode(ClockTick(21)))
    assert isinstance(out, ClockTick) and out.e2e is not None
    assert out.e2e.counter_delta == 2 and not out.e2e.counter_ok and out.e2e.crc_ok
    repeat = rx.decode(tx.encode(ClockTick(22, alive=out.alive)))
    assert isinstance(repeat, ClockTick) and repeat.e2e is not None
    assert repeat.e2e.counter_delta == 0 and not repeat.e2e.counter_ok


def test_counters_are_per_message() -> None:
    tx = Codec()
    a = [tx.encode(Heartbeat(NodeId.VCU, NodeState.READY)).data[0] >> 4 for _ in range(3)]
    b = tx.encode(Heartbeat(NodeId.GW, NodeState.READY)).data[0] >> 4
    assert a == [0, 1, 2] and b == 0


def test_flipped_bit_is_reported_not_dropped() -> None:
    tx, rx = Codec(), Codec()
    frame = tx.encode(VcuTargetAngle(9, 0.05, 3.0))
    data = bytearray(frame.data)
    data[2] ^= 0x10
    bad = can.Message(
        arbitration_id=frame.arbitration_id, is_extended_id=False, is_fd=True, data=bytes(data)
    )
    out = rx.decode(bad)
    assert isinstance(out, VcuTargetAngle)
    assert out.e2e is not None and not out.e2e.crc_ok and not out.e2e.ok


def test_foreign_error_and_remote_frames_decode_to_none() -> None:
    codec = Codec()
    assert codec.decode(can.Message(arbitration_id=0x7FF, is_extended_id=False, data=b"")) is None
    assert codec.decode(can.Message(arbitration_id=0x0A0, is_extended_id=True, data=b"")) is None
    assert (
        codec.decode(
            can.Message(arbitration_id=0x060, is_extended_id=False, is_remote_frame=True, dlc=6)
        )
        is None
    )
    assert codec.decode(can.Message(is_error_frame=True)) is None


def test_wrong_length_raises() -> None:
    with pytest.raises(BusError, match="CLK_Tick: expected 6 data bytes, got 3"):
        Codec().decode(can.Message(arbitration_id=0x060, is_extended_id=False, data=b"\0\0\0"))


def test_reserved_enum_values_decode() -> None:
    tx, rx = Codec(), Codec()
    frame = tx.encode(ClockTick(1, TickPhase(9)))
    out = rx.decode(frame)
    assert isinstance(out, ClockTick) and out.phase == 9 and out.phase.name == "RESERVED_9"


def test_encoding_is_deterministic() -> None:
    msgs = random_messages(random.Random(42))
    a = [bytes(Codec().encode(m).data) for m in msgs]
    b = [bytes(Codec().encode(m).data) for m in msgs]
    assert a == b


def test_unknown_frame_name_and_wrong_class() -> None:
    codec = Codec()
    with pytest.raises(BusError, match="no message"):
        codec.encode(ClockAck(NodeId(7), 1))
    with pytest.raises(BusError, match="cannot load the DBC"):
        Codec("/nonexistent/x.dbc")


def test_messages_are_frozen_and_replaceable() -> None:
    msg = VehPosition(2.0, 3.0)
    assert replace(msg, x=4.0).x == 4.0
    assert [f.name for f in fields(msg)] == ["alive", "e2e", "x", "y"]
