"""``hilbench busload``: exact bits, per-interval loads, every log format, stdin, bad input
(docs/network.md, "hilbench busload")."""

from __future__ import annotations

import json
import random
from pathlib import Path

import can
import numpy as np
import pytest
from typer.testing import CliRunner

from hilbench.cli.app import app
from hilbench.network.busload import MAX_INTERVALS, LoadMeter, log_busload
from tests.network.test_framelen import _classic_reference, _fd_reference

RATE = 500_000


def random_log(
    path: Path, n: int, seed: int, *, fd: bool = False
) -> list[tuple[float, tuple[int, int]]]:
    """A candump -L log of ``n`` random frames (base, extended, remote; FD when asked) and
    each frame's (timestamp, bits at nominal rate, bits at data rate) by the reference."""
    rng = random.Random(seed)
    lines: list[str] = []
    out: list[tuple[float, tuple[int, int]]] = []
    t = 10.0
    for _ in range(n):
        t += rng.uniform(0.0001, 0.004)
        ext = rng.random() < 0.3
        ident = rng.randrange(1 << 29) if ext else rng.randrange(1 << 11)
        name = f"{ident:08X}" if ext else f"{ident:03X}"
        if fd and rng.random() < 0.3:
            size = rng.choice([0, 8, 12, 16, 20, 32, 64])
            data = bytes(rng.randrange(256) for _ in range(size))
            brs = rng.random() < 0.7
            lines.append(f"({t:.6f}) vcan0 {name}##{1 if brs else 0}{data.hex().upper()}")
            out.append((t, _fd_reference(ident, data, ext, brs)))
        elif rng.random() < 0.1:
            dlc = rng.randrange(9)
            lines.append(f"({t:.6f}) vcan0 {name}#R{dlc}")
            out.append((t, (_classic_reference(ident, b"", ext, True, dlc), 0)))
        else:
            data = bytes(rng.randrange(256) for _ in range(rng.randrange(9)))
            lines.append(f"({t:.6f}) vcan0 {name}#{data.hex().upper()}")
            out.append((t, (_classic_reference(ident, data, ext, False, len(data)), 0)))
    path.write_text("\n".join(lines) + "\n", encoding="ascii")
    return out


def invoke(*args: str, stdin: bytes | None = None) -> tuple[int, str]:
    res = CliRunner().invoke(app, ["busload", *args], input=stdin)
    return res.exit_code, res.output


@pytest.mark.parametrize("fd", [False, True])
def test_bits_and_loads_equal_the_reference(tmp_path: Path, fd: bool) -> None:
    frames = random_log(tmp_path / "r.log", 2000, 7, fd=fd)
    data_rate = 2_000_000
    code, out = invoke(
        str(tmp_path / "r.log"),
        "--bitrate",
        str(RATE),
        "--data-bitrate",
        str(data_rate),
        "--interval-ms",
        "100",
        "--json",
    )
    assert code == 0, out
    doc = json.loads(out)
    assert doc["frames"] == 2000
    assert doc["nominal_bits"] == sum(b[0] for _, b in frames)
    assert doc["data_bits"] == sum(b[1] for _, b in frames)
    assert doc["bits"] == doc["nominal_bits"] + doc["data_bits"]
    assert (doc["data_bits"] > 0) == fd
    t0 = frames[0][0]
    want = [0.0] * (int((frames[-1][0] - t0) // 0.1) + 1)
    for t, (nom, fast) in frames:
        want[int((t - t0) // 0.1)] += (nom / RATE + fast / data_rate) / 0.1
    assert doc["intervals"] == pytest.approx(want, abs=1e-9)
    assert doc["load_max"] == pytest.approx(max(want[:-1]))
    wire = sum(nom / RATE + fast / data_rate for _, (nom, fast) in frames)
    first = frames[0][1][0] / RATE + frames[0][1][1] / data_rate
    assert doc["load_mean"] == pytest.approx(wire / (frames[-1][0] - t0 + first))
    assert 0.05 < doc["load_mean"] < 0.5


def test_the_table_and_stdin(tmp_path: Path) -> None:
    log = tmp_path / "r.log"
    random_log(log, 300, 1)
    code, table = invoke(str(log), "--bitrate", str(RATE))
    assert code == 0 and "load mean" in table and "(partial)" in table
    code, piped = invoke("-", "--bitrate", str(RATE), "--json", stdin=log.read_bytes())
    code2, direct = invoke(str(log), "--bitrate", str(RATE), "--json")
    assert code == code2 == 0
    assert json.loads(piped) == json.loads(direct)


@pytest.mark.parametrize("suffix", [".asc", ".blf"])
def test_asc_and_blf_give_the_candump_numbers(tmp_path: Path, suffix: str) -> None:
    log = tmp_path / "r.log"
    random_log(log, 500, 3, fd=True)
    other = tmp_path / f"r{suffix}"
    with can.Logger(str(other)) as writer:
        for msg in can.CanutilsLogReader(str(log)):
            writer.on_message_received(msg)
    a = log_busload(log, bitrate=RATE, data_bitrate=2_000_000)
    b = log_busload(other, bitrate=RATE, data_bitrate=2_000_000)
    assert (a.frames, a.bits, a.data_bits) == (b.frames, b.bits, b.data_bits)
    assert b.load_mean == pytest.approx(a.load_mean, rel=1e-4)


def test_a_dilated_runs_log_counts_each_bit_dilation_times(tmp_path: Path) -> None:
    """A realtime run with clock.dilation d spreads the bus over d times the wall time: its
    log's stamps are wall time, so ``--dilation d`` counts each bit d nominal bit times."""
    log = tmp_path / "r.log"
    random_log(log, 400, 7, fd=True)
    one = log_busload(log, bitrate=RATE, data_bitrate=2_000_000)
    three = log_busload(log, bitrate=RATE, data_bitrate=2_000_000, dilation=3.0)
    assert (three.frames, three.bits) == (one.frames, one.bits)
    # (the span includes the first frame's own wire time, also dilated: not quite 3x)
    assert three.load_mean == pytest.approx(3 * one.load_mean, rel=2e-3)
    assert three.as_json()["dilation"] == 3.0 and one.as_json()["dilation"] == 1.0


@pytest.mark.parametrize(
    ("args", "why"),
    [
        (["--bitrate", "0"], "--bitrate: expected a bit rate in (0, 1000000], got 0"),
        (["--bitrate", "2000000"], "--bitrate: expected a bit rate in (0, 1000000]"),
        (["--bitrate", "500000", "--data-bitrate", "250000"], "--data-bitrate: expected a data"),
        (["--bitrate", "500000", "--interval-ms", "0"], "--interval-ms: expected a number > 0"),
        (["--bitrate", "500000", "--dilation", "0"], "--dilation: expected a number in (0, 1000]"),
        (["--bitrate", "500000", "--dilation", "nan"], "--dilation: expected a number in"),
        (["--bitrate", "500000", "--dilation", "1e9"], "--dilation: expected a number in"),
    ],
)
def test_bad_options(tmp_path: Path, args: list[str], why: str) -> None:
    log = tmp_path / "r.log"
    random_log(log, 5, 1)
    code, out = invoke(str(log), *args)
    assert code == 2
    assert out.strip().splitlines() == [f"error: {why}" + out.strip().split(why, 1)[1]]


@pytest.mark.parametrize(
    ("body", "why"),
    [
        (b"", "expected a CAN log with at least one frame, got none"),
        (b"(1.0) vcan0 12G#00\n", "expected a candump -L frame at line 1"),
        (b"(1.0) vcan0 123#00\n(1e9) vcan0 123#00\n", f"at most {MAX_INTERVALS:,} intervals"),
        (b"LOGG" + bytes(100), "expected a BLF frame"),
        (b"(1.0) vcan0 123#00\n(nan) vcan0 123#00\n", "frame 2: expected a finite timestamp"),
        (b"(1.0) vcan0 123#00\n(inf) vcan0 123#00\n", "frame 2: expected a finite timestamp"),
        (b"(1.0) vcan0 123#00\n(1e300) vcan0 123#00\n", "intervals of 1000 ms"),
    ],
)
def test_bad_logs(tmp_path: Path, body: bytes, why: str) -> None:
    log = tmp_path / "bad.bin"
    log.write_bytes(body)
    code, out = invoke(str(log), "--bitrate", str(RATE))
    assert code == 2, out
    assert len(out.strip().splitlines()) == 1 and why in out and str(log) in out
    code, out = invoke(str(tmp_path / "missing.log"), "--bitrate", str(RATE))
    assert code == 2 and "expected an existing CAN log, got no such file" in out


@pytest.mark.parametrize("seed", range(5))
def test_a_bounded_load_meter_agrees_with_the_whole_count(seed: int) -> None:
    """LoadMeter(keep=N), the live view's, gives the figures of the unbounded one (the count of
    ``hilbench busload``) at every frame: out-of-order stamps, gaps longer than N intervals."""
    rng = np.random.default_rng(seed)
    whole = LoadMeter(500_000, 2_000_000, 0.01)
    bounded = LoadMeter(500_000, 2_000_000, 0.01, keep=4)
    t = float(rng.uniform(0, 100))
    for _ in range(3000):
        jump = rng.random()
        t += float(rng.exponential(2e-4)) if jump < 0.98 else float(rng.uniform(0.0, 0.2))
        stamp = t - float(rng.uniform(0, 1e-3)) if rng.random() < 0.05 else t
        nominal, fast = int(rng.integers(44, 160)), int(rng.integers(0, 600))
        for m in (whole, bounded):
            m.add(stamp, nominal, fast)
        loads = whole.intervals()
        assert bounded.intervals() == loads[-5:]
        assert bounded.last_complete == (loads[-2] if len(loads) > 1 else None)
        complete = loads[:-1] if len(loads) > 1 else loads
        assert bounded.max_complete == pytest.approx(max(complete), abs=1e-15)
        assert bounded.mean == whole.mean and bounded.span_s == whole.span_s
    assert len(whole.intervals()) > 100
