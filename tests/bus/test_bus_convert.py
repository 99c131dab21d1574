"""Converters and assemblers: VehicleState and delay-path types through the wire and back."""

from __future__ import annotations

import random
from collections.abc import Sequence

import pytest

from hilbench.bus import (
    STAMP_PERIOD_S,
    BusMessage,
    Codec,
    FeedbackAssembler,
    SbwArrival,
    StateAssembler,
    VcuTargetAngle,
    arrival_to_message,
    command_to_message,
    latch_to_messages,
    message_to_command,
    state_to_messages,
)
from hilbench.delay.types import ArrivalReport, Command, Latch, LatchReport
from hilbench.vehicle.state import VehicleState


def _wire(tx: Codec, rx: Codec, msgs: Sequence[BusMessage]) -> list[BusMessage]:
    out = []
    for m in msgs:
        d = rx.decode(tx.encode(m))
        assert d is not None
        out.append(d)
    return out


def test_state_round_trip_any_frame_order() -> None:
    rng = random.Random(3)
    tx, rx = Codec(), Codec()
    asm = StateAssembler()
    for k in range(40):  # the alive counter (the tie) wraps at 16
        s = VehicleState(
            t=0.02 * k,
            x=100.0 + 33.3 * 0.02 * k,
            y=rng.uniform(-4, 4),
            psi=rng.uniform(-0.3, 0.3),
            vx=33.3,
            vy=rng.uniform(-1, 1),
            r=rng.uniform(-0.5, 0.5),
            delta=rng.uniform(-0.17, 0.17),
            delta_rate=rng.uniform(-1, 1),
            ay=rng.uniform(-9, 9),
        )
        frames = _wire(tx, rx, state_to_messages(s, k))
        rng.shuffle(frames)
        results = [asm.add(f) for f in frames]
        assert results[:-1] == [None] * 5
        got = results[-1]
        assert got is not None
        assert got.t == pytest.approx(s.t, abs=0.5e-6)
        for name, tol in [
            ("x", 5e-5),
            ("y", 5e-5),
            ("psi", 5e-8),
            ("vx", 5e-7),
            ("vy", 5e-7),
            ("r", 5e-7),
            ("delta", 5e-8),
            ("delta_rate", 5e-7),
            ("ay", 5e-5),
        ]:
            assert abs(getattr(got, name) - getattr(s, name)) <= tol * (1 + 1e-9), name
    assert asm.dropped == 0


def test_state_time_unwraps_across_the_stamp_wrap() -> None:
    tx, rx = Codec(), Codec()
    asm = StateAssembler(reference_s=STAMP_PERIOD_S - 1.0)
    times = []
    for k, t in enumerate([STAMP_PERIOD_S - 0.02, STAMP_PERIOD_S + 0.0, STAMP_PERIOD_S + 0.02]):
        s = VehicleState(t=t, x=0, y=0, psi=0, vx=30, vy=0, r=0, delta=0)
        got = None
        for f in _wire(tx, rx, state_to_messages(s, k)):
            got = asm.add(f) or got
        assert got is not None
        times.append(got.t)
    assert times == pytest.approx(
        [STAMP_PERIOD_S - 0.02, STAMP_PERIOD_S, STAMP_PERIOD_S + 0.02], abs=1e-6
    )


def test_state_assembler_bounds_incomplete_samples() -> None:
    tx, rx = Codec(), Codec()
    asm = StateAssembler(max_pending=2)
    for k in range(5):
        s = VehicleState(t=0.02 * k, x=0, y=0, psi=0, vx=30, vy=0, r=0, delta=0)
        asm.add(_wire(tx, rx, state_to_messages(s, k))[0])  # only the stamp frame
    assert asm.dropped == 3


def test_command_round_trip_with_wrapped_seq() -> None:
    tx, rx = Codec(), Codec()
    cmd = Command(seq=70000, value=-0.0345678, sent_s=5000.0)
    out = _wire(tx, rx, [command_to_message(cmd)])[0]
    assert isinstance(out, VcuTargetAngle)
    back = message_to_command(out, seq_reference=69990, time_reference_s=4999.9)
    assert back.seq == 70000 and back.sent_s == pytest.approx(5000.0, abs=1e-9)
    assert back.value == pytest.approx(cmd.value, abs=5e-8)


def test_feedback_recovers_every_delay_including_overwritten_commands() -> None:
    """Fig. 2: commands 1 and 2 arrive in one SBW cycle; only 2 is applied, 1 is overwritten.

    The VCU still learns both delays: 1 from its arrival report, 2 from the latch.
    """
    sbw, vcu = Codec(), Codec()
    fb = FeedbackAssembler()
    c0, c1, c2 = (Command(k, 0.01 * k, 0.02 * k) for k in range(3))
    for c in (c0, c1, c2):
        fb.note_sent(c)
    frames: list[BusMessage] = [arrival_to_message(ArrivalReport(0, c0.sent_s, 0.013))]
    frames += latch_to_messages(Latch(at_s=0.02, applied=c0, arrived_s=0.013, fresh=True))
    frames += [
        arrival_to_message(ArrivalReport(1, c1.sent_s, 0.047)),
        arrival_to_message(ArrivalReport(2, c2.sent_s, 0.052)),
    ]
    frames += latch_to_messages(
        Latch(at_s=0.06, applied=c2, arrived_s=0.052, fresh=True, overwritten=(c1,))
    )
    for f in _wire(sbw, vcu, frames):
        assert fb.add(f)
    got = fb.take()
    assert [a.seq for a in got.arrivals] == [0, 1, 2]
    assert [a.sent_s for a in got.arrivals] == pytest.approx([0.0, 0.02, 0.04], abs=1e-9)
    assert [a.arrived_s for a in got.arrivals] == pytest.approx([0.013, 0.047, 0.052], abs=1e-9)
    assert got.latches == (LatchReport(0.02, 0, 0.0, 0.013), LatchReport(0.06, 2, 0.04, 0.052))
    assert fb.take().latches == ()
    tau = [lat.latched_s - lat.sent_s for lat in got.latches if lat.sent_s is not None]
    assert tau == pytest.approx([0.02, 0.02])


def test_feedback_no_command_and_bad_crc() -> None:
    sbw, vcu = Codec(), Codec()
    fb = FeedbackAssembler()
    frames = _wire(sbw, vcu, latch_to_messages(Latch(0.0, None, None, fresh=False)))
    for f in frames:
        fb.add(f)
    assert fb.take().latches == (LatchReport(0.0, None, None, None),)
    frame = sbw.encode(SbwArrival(5, 0.1))
    frame.data[0] ^= 1
    bad = vcu.decode(frame)
    assert bad is not None and fb.add(bad)
    assert fb.rejected == 1 and fb.take().arrivals == ()


def test_feedback_unwraps_seq_and_stamps_across_wraps() -> None:
    sbw, vcu = Codec(), Codec()
    fb = FeedbackAssembler(reference_s=STAMP_PERIOD_S - 0.5)
    cmd = Command(seq=65536 * 2 + 3, value=0.0, sent_s=STAMP_PERIOD_S - 0.01)
    fb.note_sent(cmd)
    frames: list[BusMessage] = [
        arrival_to_message(ArrivalReport(cmd.seq, cmd.sent_s, STAMP_PERIOD_S + 0.005))
    ]
    frames += latch_to_messages(Latch(STAMP_PERIOD_S + 0.01, cmd, STAMP_PERIOD_S + 0.005, True))
    for f in _wire(sbw, vcu, frames):
        fb.add(f)
    got = fb.take()
    assert got.arrivals[0].seq == cmd.seq
    assert got.arrivals[0].arrived_s == pytest.approx(STAMP_PERIOD_S + 0.005, abs=1e-9)
    lat = got.latches[0]
    assert lat.seq == cmd.seq and lat.sent_s is not None
    assert lat.latched_s - lat.sent_s == pytest.approx(0.02, abs=1e-9)


def test_unknown_arrival_is_counted_not_invented() -> None:
    sbw, vcu = Codec(), Codec()
    fb = FeedbackAssembler()
    for f in _wire(sbw, vcu, [SbwArrival(9, 0.1)]):
        fb.add(f)
    assert fb.unmatched == 1 and fb.take().arrivals == ()


def test_latch_assembler_joins_parts_in_any_order_and_bounds_the_rest() -> None:
    from hilbench.bus.domain import LatchAssembler

    sbw, vcu = Codec(), Codec()
    cmd = Command(3, 0.1, 0.04)
    parts = _wire(
        sbw, vcu, latch_to_messages(Latch(at_s=0.06, applied=cmd, arrived_s=0.05, fresh=True))
    )
    asm = LatchAssembler(max_pending=1)
    got = [asm.add(p) for p in reversed(parts)]  # type: ignore[arg-type]
    assert got[:2] == [None, None] and got[2] is not None
    rep = got[2].report(0.0, 0)
    assert rep.seq == 3
    assert (rep.latched_s, rep.sent_s, rep.arrived_s) == pytest.approx((0.06, 0.04, 0.05))
    assert got[2].mailbox.overwritten == 0 and got[2].status.fresh
    other = _wire(sbw, vcu, latch_to_messages(Latch(0.08, None, None, fresh=False)))
    asm.add(other[0])  # type: ignore[arg-type]
    asm.add(parts[0])  # type: ignore[arg-type]  # a new counter: the oldest incomplete goes
    assert asm.dropped == 1
