"""ASC header and lines as CANoe wants them, channel numbering, export errors."""

from __future__ import annotations

import re
from datetime import datetime
from pathlib import Path

import can
import pytest

from hilbench.convert import (
    CanoeAscWriter,
    asc_date,
    assign_channels,
    export_log,
    parse_channel_map,
    scan_log,
)
from hilbench.errors import ConfigError, InputError

from .conftest import bench_frames, write_log

DATE = re.compile(r"^[A-Z][a-z]{2} [A-Z][a-z]{2} \d{2} \d{2}:\d{2}:\d{2}\.\d{3} \d{4}$")


def test_asc_header_is_canoe_shaped(bench_log: Path, tmp_path: Path) -> None:
    out = tmp_path / "run.asc"
    export_log(bench_log, "asc", out)
    lines = out.read_text().splitlines()
    assert lines[0].startswith("date ") and DATE.match(lines[0][5:]), lines[0]
    assert lines[1] == "base hex  timestamps absolute"
    assert lines[2] == "internal events logged"
    assert lines[3] == "// version 9.0.0"
    begin = next(i for i, line in enumerate(lines) if line.startswith("Begin Triggerblock"))
    assert all(line.startswith("//") for line in lines[3:begin])
    assert "// channel 1 = vcan0" in lines
    assert "// message 0A0 VCU_TargetAngle (CAN FD, 12 bytes)" in lines
    assert lines[begin] == "Begin Triggerblock " + lines[0][5:]
    assert lines[begin + 1] == "   0.000000 Start of measurement"
    assert lines[-1] == "End TriggerBlock"
    events = lines[begin + 1 : -1]
    stamps = [float(e.split()[0]) for e in events]
    assert stamps == sorted(stamps)
    # first frame at 1700000000.000017: 17 us after the ms-floored header date
    assert events[1].split()[0] == "0.000017"
    fd = [e for e in events if " CANFD " in e]
    classic = [e for e in events if re.match(r"^\s*\d+\.\d{6} 1  ", e)]
    assert fd and classic
    for e in fd:
        f = e.split()
        assert f[1:4] == ["CANFD", "1", "Rx"]
        if f[5].isdigit():  # no symbolic name: only the foreign 64-byte frame
            assert f[4] == "1ABCDE0x"
            continue
        assert f[5] in ("VCU_TargetAngle", "SBW_TargetAngle")
        assert f[6:10] == ["1", "0", "9", "12"]  # BRS, ESI, DLC code 9 = 12 bytes, length
        assert f[10 + 12 + 2] == "3000"  # flags: EDL | BRS (bits 12, 13)


def test_asc_date_is_locale_free_and_millisecond() -> None:
    dt = datetime(2024, 3, 5, 7, 8, 9, 987654)
    assert asc_date(dt) == "Tue Mar 05 07:08:09.987 2024"


def test_empty_asc_is_well_formed(tmp_path: Path) -> None:
    out = tmp_path / "empty.asc"
    with CanoeAscWriter(out, start_s=1_700_000_000.5) as w:
        assert w is not None
    lines = out.read_text().splitlines()
    assert lines[-3].startswith("Begin Triggerblock")
    assert lines[-2].endswith("Start of measurement")
    assert lines[-1] == "End TriggerBlock"
    assert list(can.ASCReader(str(out))) == []


def test_two_interfaces_get_channels_one_and_two(tmp_path: Path) -> None:
    log = tmp_path / "two.log"
    a = tmp_path / "a.log"
    b = tmp_path / "b.log"
    frames = bench_frames(periods=2)
    write_log(a, frames, channel="vcan0")
    write_log(b, frames, channel="can7")
    # interleave: can7 lines first, so first appearance decides the numbering
    log.write_text(b.read_text() + a.read_text())
    summary = scan_log(log)
    assert summary.interfaces == ("can7", "vcan0")
    assert not summary.in_order
    out = tmp_path / "two.blf"
    res = export_log(log, "blf", out)
    assert res.channels == {"can7": 1, "vcan0": 2}
    with can.BLFReader(str(out)) as r:
        channels = [m.channel for m in r]
    n = len(channels) // 2
    assert channels == [0] * n + [1] * n
    res = export_log(log, "blf", out, channel_map={"vcan0": 1})
    assert res.channels == {"can7": 2, "vcan0": 1}


def test_channel_map_parsing() -> None:
    assert parse_channel_map("vcan0=1, can1=3") == {"vcan0": 1, "can1": 3}
    for bad in ("vcan0", "vcan0=x", "vcan0=0", "vcan0=256", "a=1,b=1", "a=1,a=2", "=1"):
        with pytest.raises(ConfigError):
            parse_channel_map(bad)
    assert assign_channels(("x", "y", "z"), {"y": 1}) == {"x": 2, "y": 1, "z": 3}
    assert assign_channels(("x", ""), None) == {"x": 1, "": 1}


def test_export_errors(bench_log: Path, tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="unknown export format"):
        export_log(bench_log, "trc")
    with pytest.raises(ConfigError, match="--decoded"):
        export_log(bench_log, "asc", decoded=True)
    with pytest.raises(ConfigError, match="overwrite"):
        export_log(bench_log, "csv", bench_log)
    with pytest.raises(ConfigError, match="cannot load"):
        export_log(bench_log, "asc", tmp_path / "x.asc", dbc=tmp_path / "missing.dbc")
    bad = tmp_path / "bad.log"
    bad.write_text("(1700000000.000000) vcan0 123#11\n(1700000000.000001) vcan0 123#ZZ\n")
    with pytest.raises(InputError, match="line 2: expected hex data"):
        export_log(bad, "asc", tmp_path / "bad.asc")


def test_mf4_without_asammdf_names_the_extra(
    bench_log: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "asammdf" else real(name, *a)
    )
    with pytest.raises(ConfigError, match=r"hilbench\[mf4\]"):
        export_log(bench_log, "mf4", tmp_path / "x.mf4")
