"""Export round trips: BLF, ASC, CSV and MF4 read back by python-can equal the candump log."""

from __future__ import annotations

import csv
import os
import time
from collections.abc import Iterator
from pathlib import Path

import can
import pytest

from hilbench.bus import Codec, VcuTargetAngle, read_candump_log
from hilbench.convert import export_log

TOL_S = 1e-6


def _same(a: can.Message, b: can.Message, *, fd_flags: bool = True) -> None:
    where = f"frame 0x{a.arbitration_id:X} at {a.timestamp:.6f}"
    assert b.arbitration_id == a.arbitration_id, where
    assert b.is_extended_id == a.is_extended_id, where
    assert b.is_remote_frame == a.is_remote_frame, where
    assert b.dlc == a.dlc, where
    if not a.is_remote_frame:
        assert bytes(b.data) == bytes(a.data), where
    assert abs(b.timestamp - a.timestamp) <= TOL_S, f"{where}: {b.timestamp:.7f}"
    if fd_flags:
        assert b.is_fd == a.is_fd, where
        assert b.bitrate_switch == a.bitrate_switch, where
        assert b.error_state_indicator == a.error_state_indicator, where


def _compare(log: Path, back: list[can.Message], *, fd_flags: bool = True) -> None:
    original = list(read_candump_log(log))
    assert len(back) == len(original) > 0
    assert any(m.is_fd for m in original) and any(not m.is_fd for m in original)
    for a, b in zip(original, back, strict=True):
        _same(a, b, fd_flags=fd_flags)


def test_blf_round_trip(bench_log: Path, tmp_path: Path) -> None:
    out = tmp_path / "run.blf"
    res = export_log(bench_log, "blf", out)
    assert res.frames == len(list(read_candump_log(bench_log)))
    assert res.channels == {"vcan0": 1}
    with can.BLFReader(str(out)) as reader:
        back = list(reader)
    _compare(bench_log, back)
    # BLF channel 1 is python-can channel 0 (its reader subtracts 1)
    assert {m.channel for m in back} == {0}


def test_asc_round_trip(bench_log: Path, tmp_path: Path) -> None:
    out = tmp_path / "run.asc"
    export_log(bench_log, "asc", out)
    with can.ASCReader(str(out), relative_timestamp=False) as reader:
        back = list(reader)
    _compare(bench_log, back)
    assert {m.channel for m in back} == {0}
    text = out.read_text()
    assert "CANFD   1 Rx         A0  VCU_TargetAngle " in text
    assert "CANFD   1 Rx         A1  SBW_TargetAngle " in text


@pytest.fixture
def other_timezone() -> Iterator[None]:
    old = os.environ.get("TZ")
    os.environ["TZ"] = "America/New_York"
    time.tzset()
    try:
        yield
    finally:
        if old is None:
            del os.environ["TZ"]
        else:
            os.environ["TZ"] = old
        time.tzset()


@pytest.mark.usefixtures("other_timezone")
def test_asc_round_trip_in_another_time_zone(bench_log: Path, tmp_path: Path) -> None:
    out = tmp_path / "run.asc"
    export_log(bench_log, "asc", out)
    assert out.read_text().splitlines()[0] == "date Tue Nov 14 17:13:20.000 2023"
    with can.ASCReader(str(out), relative_timestamp=False) as reader:
        _compare(bench_log, list(reader))


def test_plain_csv_is_python_can_format(bench_log: Path, tmp_path: Path) -> None:
    out = tmp_path / "run.csv"
    export_log(bench_log, "csv", out)
    assert out.read_text().splitlines()[0] == (
        "timestamp,arbitration_id,extended,remote,error,dlc,data"
    )
    with can.CSVReader(str(out)) as reader:
        back = list(reader)
    # python-can's CSV has no FD/BRS/ESI columns: everything else survives
    _compare(bench_log, back, fd_flags=False)


def _key(m: can.Message) -> tuple[int, int, bytes]:
    return round(m.timestamp * 1e6), m.arbitration_id, bytes(m.data or b"")


@pytest.mark.parametrize("batch", [7, 4096])
def test_mf4_round_trip(
    bench_log: Path, tmp_path: Path, batch: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    pytest.importorskip("asammdf")
    from hilbench.convert import export as export_module

    monkeypatch.setattr(export_module._Mf4Writer, "BATCH", batch)
    out = tmp_path / "run.mf4"
    export_log(bench_log, "mf4", out)
    with can.MF4Reader(str(out)) as reader:
        back = sorted(reader, key=lambda m: m.timestamp)
    original = sorted(read_candump_log(bench_log), key=lambda m: m.timestamp)
    assert len(back) == len(original)
    # MF4 groups data and remote frames separately: compare as multisets per stamp
    by_key = {_key(m): m for m in back}
    for a in original:
        _same(a, by_key[_key(a)])
    assert {m.channel for m in back} == {1}  # MDF BusChannel 1


def test_mf4_attaches_the_dbc(bench_log: Path, tmp_path: Path) -> None:
    asammdf = pytest.importorskip("asammdf")
    out = tmp_path / "run.mf4"
    export_log(bench_log, "mf4", out)
    mdf = asammdf.MDF(str(out))
    try:
        names = [a.file_name for a in mdf.attachments]
        assert any(str(n).endswith("hilbench.dbc") for n in names)
        assert abs(mdf.header.start_time.timestamp() - 1_700_000_000.000017) < 1e-3
    finally:
        mdf.close()


def test_decoded_csv_has_physical_values(bench_log: Path) -> None:
    res = export_log(bench_log, "csv", decoded=True)
    out = bench_log.with_suffix(".signals.csv")
    assert res.out == out
    with out.open(newline="") as f:
        rows = list(csv.DictReader(f))
    codec = Codec()
    targets = [r for r in rows if r["name"] == "VCU_TargetAngle"]
    assert len(targets) == 25
    for frame, row in zip(
        (m for m in read_candump_log(bench_log) if m.arbitration_id == 0x0A0), targets, strict=True
    ):
        msg = codec.decode(frame)
        assert isinstance(msg, VcuTargetAngle)
        assert row["fd"] == "1" and row["brs"] == "1" and row["length"] == "12"
        angle = float(row["VCU_TargetAngle.TargetAngle [rad]"])
        assert angle == pytest.approx(msg.angle, abs=1e-12)
        assert int(row["VCU_TargetAngle.Seq"]) == msg.seq
        assert row["channel"] == "1" and row["interface"] == "vcan0"
    foreign = [r for r in rows if r["id"] == "0x18FF1234"]
    assert foreign and foreign[0]["name"] == "" and foreign[0]["extended"] == "1"
    # t_s is exact to the microsecond from the first frame
    assert rows[0]["t_s"] == "0.000000"
    assert all(r["decode_error"] == "" for r in rows)
