"""Shared fixtures: a bench log written by CandumpLogWriter from Codec-encoded frames."""

from __future__ import annotations

import random
from pathlib import Path

import can
import pytest

from hilbench.bus import (
    CandumpLogWriter,
    ClockTick,
    Codec,
    GwDiag,
    Heartbeat,
    NodeId,
    NodeState,
    SbwArrival,
    VcuTargetAngle,
    latch_to_messages,
    state_to_messages,
)
from hilbench.delay.types import Command, Latch
from hilbench.vehicle.state import VehicleState

TS = 0.02


def bench_frames(periods: int = 25, seed: int = 7) -> list[tuple[float, can.Message]]:
    """(virtual time s, frame) of a few lockstep periods: state, commands, forwards, status.

    Delays are drawn from a seeded RNG and stamps are deliberately off the millisecond grid
    (odd microseconds), so a writer that rounds stamps to ms would fail.
    """
    rng = random.Random(seed)
    codec = Codec()
    out: list[tuple[float, can.Message]] = []
    for k in range(periods):
        t = k * TS + 0.000017
        state = VehicleState(
            t=t,
            x=100 + 33.3 * t,
            y=0.1 * k,
            psi=0.001 * k,
            vx=33.3,
            vy=-0.01,
            r=0.02,
            delta=0.001 * k,
            delta_rate=0.0,
            ay=0.5,
        )
        out.append((t, codec.encode(ClockTick(k))))
        out += [(t, codec.encode(m)) for m in state_to_messages(state, k)]
        cmd = Command(seq=k, value=0.01 * rng.uniform(-1, 1), sent_s=t + 0.000003)
        target = codec.encode(VcuTargetAngle(cmd.seq, cmd.value, cmd.sent_s))
        out.append((t + 0.000003, target))
        delay = rng.uniform(0, 3 * TS) + 0.0000011
        out.append((t + delay, codec.forward(target)))
        out.append((t + delay, codec.encode(GwDiag(k, delay))))
        out.append((t + delay + 0.000001, codec.encode(SbwArrival(k, t + delay))))
        latch = Latch(t + TS, cmd, t + delay, True)
        out += [(t + TS, codec.encode(m)) for m in latch_to_messages(latch)]
        if k % 5 == 0:
            out.append((t + 0.000009, codec.encode(Heartbeat(NodeId.SBW, NodeState.RUNNING))))
    out.sort(key=lambda p: p[0])
    return out


def foreign_frames(t0: float) -> list[tuple[float, can.Message]]:
    """Frames a real bus also carries: an extended id, a remote frame, a 64-byte FD frame."""
    return [
        (t0, can.Message(arbitration_id=0x18FF1234, is_extended_id=True, data=b"\x01\x02\x03")),
        (t0 + 0.0001, can.Message(arbitration_id=0x321, is_remote_frame=True, dlc=2)),
        (
            t0 + 0.0002,
            can.Message(
                arbitration_id=0x1ABCDE0,
                is_extended_id=True,
                is_fd=True,
                bitrate_switch=False,
                data=bytes(range(64)),
            ),
        ),
    ]


def write_log(path: Path, frames: list[tuple[float, can.Message]], channel: str = "vcan0") -> None:
    """Write ``frames`` through CandumpLogWriter with a virtual clock."""
    now = [0.0]
    with CandumpLogWriter(path, channel, clock=lambda: now[0]) as w:
        for t, msg in frames:
            now[0] = t
            w(msg)


@pytest.fixture
def bench_log(tmp_path: Path) -> Path:
    """A bench log (classic and CAN FD frames) plus a few foreign frames, on vcan0."""
    frames = bench_frames()
    frames += foreign_frames(frames[-1][0] + 0.001)
    path = tmp_path / "can.log"
    write_log(path, frames)
    return path
