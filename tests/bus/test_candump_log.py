"""candump -L writer: exact format, python-can reader, cantools decode, flushing, determinism."""

from __future__ import annotations

import re
import subprocess
import sys
import time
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
    open_bus,
    read_candump_log,
    state_to_messages,
)
from hilbench.delay.types import Command, Latch
from hilbench.vehicle.state import VehicleState
from tests.helpers import ROOT

DBC = ROOT / "dbc" / "hilbench.dbc"
LINE = re.compile(
    r"^\(\d+\.\d{6}\) \S+ (?:[0-9A-F]{3}|[0-9A-F]{8})"
    r"#(?:R[0-9A-F]?|#[0-9A-F](?:[0-9A-F]{2})*|(?:[0-9A-F]{2})*)$"
)


def _bench_frames() -> list[can.Message]:
    codec = Codec()
    state = VehicleState(
        t=0.02,
        x=101.5,
        y=0.25,
        psi=0.01,
        vx=33.3,
        vy=-0.1,
        r=0.05,
        delta=0.002,
        delta_rate=0.01,
        ay=1.5,
    )
    cmd = Command(seq=1, value=0.0123, sent_s=0.02)
    target = codec.encode(VcuTargetAngle(cmd.seq, cmd.value, cmd.sent_s))
    frames = [
        codec.encode(ClockTick(1)),
        *(codec.encode(m) for m in state_to_messages(state, 1)),
        target,
        codec.forward(target),
        codec.encode(SbwArrival(1, 0.031)),
        *(codec.encode(m) for m in latch_to_messages(Latch(0.04, cmd, 0.031, True))),
        codec.encode(GwDiag(1, 0.011)),
        codec.encode(Heartbeat(NodeId.SBW, NodeState.RUNNING)),
    ]
    return frames


def test_exact_hand_written_lines(tmp_path: Path) -> None:
    t = [0.123456]
    path = tmp_path / "x.log"
    with CandumpLogWriter(path, "vcan0", clock=lambda: t[0]) as w:
        w(can.Message(arbitration_id=0x123, is_extended_id=False, data=bytes.fromhex("DEADBEEF")))
        t[0] = 1.5
        w(can.Message(arbitration_id=0x12345678, is_extended_id=True, data=b"\x01"))
        w(can.Message(arbitration_id=0x7FF, is_extended_id=False, is_remote_frame=True, dlc=0))
        w(can.Message(arbitration_id=0x001, is_extended_id=False, is_remote_frame=True, dlc=3))
        w(
            can.Message(
                arbitration_id=0x0A0,
                is_extended_id=False,
                is_fd=True,
                bitrate_switch=True,
                data=bytes(range(12)),
            )
        )
        w(can.Message(arbitration_id=0x010, is_extended_id=False, data=b""))
    assert path.read_text() == (
        "(1700000000.123456) vcan0 123#DEADBEEF\n"
        "(1700000001.500000) vcan0 12345678#01\n"
        "(1700000001.500000) vcan0 7FF#R\n"
        "(1700000001.500000) vcan0 001#R3\n"
        "(1700000001.500000) vcan0 0A0##5000102030405060708090A0B\n"
        "(1700000001.500000) vcan0 010#\n"
    )


def test_frame_timestamp_used_without_clock(tmp_path: Path) -> None:
    path = tmp_path / "x.log"
    with CandumpLogWriter(path, "can1") as w:
        w(
            can.Message(
                timestamp=1700000000.5, arbitration_id=0x5, is_extended_id=False, data=b"\xab"
            )
        )
    assert path.read_text() == "(1700000000.500000) can1 005#AB\n"


def test_bench_log_matches_format_and_reads_back(tmp_path: Path) -> None:
    frames = _bench_frames()
    path = tmp_path / "bench.log"
    with CandumpLogWriter(path, "vcan0", clock=lambda: 0.04) as w:
        for f in frames:
            w(f)
    lines = path.read_text().splitlines()
    assert len(lines) == len(frames)
    for line in lines:
        assert LINE.match(line), line
    back = list(read_candump_log(path))
    assert [(m.arbitration_id, m.is_extended_id, m.is_fd, bytes(m.data)) for m in back] == [
        (f.arbitration_id, f.is_extended_id, f.is_fd, bytes(f.data)) for f in frames
    ]
    assert all(m.timestamp == pytest.approx(1700000000.04) for m in back)
    codec = Codec()
    assert all(codec.decode(m) is not None for m in back)


@pytest.mark.slow
def test_cantools_decode_reads_every_line(tmp_path: Path) -> None:
    path = tmp_path / "bench.log"
    with CandumpLogWriter(path, "vcan0", clock=lambda: 1.0) as w:
        for f in _bench_frames():
            w(f)
    out = subprocess.run(
        [sys.executable, "-m", "cantools", "decode", "--single-line", str(DBC)],
        input=path.read_text(),
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    ).stdout.splitlines()
    names = [line.split(" :: ", 1)[1].split("(", 1)[0] for line in out]
    assert len(out) == len(_bench_frames())
    assert "Unknown" not in " ".join(out)
    assert names[:2] == ["CLK_Tick", "VEH_Stamp"]
    assert "VCU_TargetAngle" in names and "SBW_TargetAngle" in names and "SBW_Status" in names


def test_flushes_every_n_frames_and_on_close(tmp_path: Path) -> None:
    path = tmp_path / "f.log"
    frame = can.Message(arbitration_id=0x1, is_extended_id=False, data=b"\x00")
    w = CandumpLogWriter(path, clock=lambda: 0.0, flush_every=4)
    for _ in range(3):
        w(frame)
    assert path.read_text() == ""
    w(frame)
    assert len(path.read_text().splitlines()) == 4
    w(frame)
    w.stop()
    assert len(path.read_text().splitlines()) == 5
    w.stop()  # idempotent


def test_logs_are_deterministic(tmp_path: Path) -> None:
    texts = []
    for run in range(2):
        path = tmp_path / f"{run}.log"
        with CandumpLogWriter(path, clock=lambda: 12.34) as w:
            for f in _bench_frames():
                w(f)
        texts.append(path.read_bytes())
    assert texts[0] == texts[1]


def test_writer_as_listener_on_a_virtual_bus(tmp_path: Path) -> None:
    path = tmp_path / "notifier.log"
    tx = open_bus("virtual", "log-listener-test")
    rx = open_bus("virtual", "log-listener-test")
    writer = CandumpLogWriter(path, "vcan0", clock=lambda: 0.0, flush_every=1)
    notifier = can.Notifier(rx, [writer], timeout=0.05)
    frames = _bench_frames()
    try:
        for f in frames:
            tx.send(f)
        for _ in range(500):  # wait (up to 5 s) for the notifier thread
            if writer.frames == len(frames):
                break
            time.sleep(0.01)
    finally:
        notifier.stop()
        tx.shutdown()
        rx.shutdown()
    back = list(read_candump_log(path))
    assert [bytes(m.data) for m in back] == [bytes(f.data) for f in frames]


def test_fd_flags_as_the_kernel_hands_them_and_both_forms_read(tmp_path: Path) -> None:
    """FD lines carry CANFD_FDF (4) as a 6.x kernel's candump writes them: BRS -> ``##5``,
    ESI -> ``##6``, neither -> ``##4``; ``##1`` (older hilbench, older kernels) still reads."""
    path = tmp_path / "fd.log"
    with CandumpLogWriter(path, "vcan0", clock=lambda: 0.0) as w:
        for brs, esi in ((True, False), (False, True), (False, False), (True, True)):
            w(
                can.Message(
                    arbitration_id=0x0A1,
                    is_extended_id=False,
                    is_fd=True,
                    bitrate_switch=brs,
                    error_state_indicator=esi,
                    data=b"\x01\x02",
                )
            )
    flags = [line.split("##")[1][0] for line in path.read_text().splitlines()]
    assert flags == ["5", "6", "4", "7"]
    old = tmp_path / "old.log"
    old.write_text(
        "(1700000000.000000) vcan0 0A1##10102\n(1700000000.000000) vcan0 0A1##50102\n",
        encoding="ascii",
    )
    back = list(read_candump_log(old))
    assert [(m.is_fd, m.bitrate_switch, m.error_state_indicator) for m in back] == [
        (True, True, False),
        (True, True, False),
    ]
    assert [(m.bitrate_switch, m.error_state_indicator) for m in read_candump_log(path)] == [
        (True, False),
        (False, True),
        (False, False),
        (True, True),
    ]


def test_parse_candump_lines_gives_none_for_a_bad_line_and_goes_on() -> None:
    from hilbench.bus.log import parse_candump_lines

    lines = ["(1.000001) vcan0 123#DEAD", "", "not a candump line", "(2.5) vcan0 12345678#00"]
    got = list(parse_candump_lines(lines))
    assert len(got) == 3 and got[1] is None
    first, last = got[0], got[2]
    assert first is not None and first.arbitration_id == 0x123 and bytes(first.data) == b"\xde\xad"
    assert last is not None and last.is_extended_id and last.timestamp == 2.5
