"""Fuzz on real vcan0 with can-utils' own ``cangen`` (issue: faults, "Fuzz").

``cangen vcan0 -g 1 -I r -L r -D r`` sends random classic frames (random 11-bit IDs, ours
included, random lengths and data) every millisecond while the bench runs as three processes
on vcan0.  In lockstep the result must equal the clean run's; in realtime the run must finish
with every node alive; in both, every frame a node reports having sent is in ``bus.log``.
"""

from __future__ import annotations

import contextlib
import json
import shutil
import signal
import subprocess
import time
from collections import Counter
from collections.abc import Iterator
from pathlib import Path

import can
import pytest

from hilbench.bus import Codec
from hilbench.errors import HilbenchError
from hilbench.nodes import BenchContext, run_bench
from hilbench.scenario import load_scenario
from tests.helpers import assert_nothing_lost, scenario_file

#: 1 kHz as the issue asks, bounded: a lockstep run in the VM takes minutes of wall time, and
#: 10 000 frames are ~10 s of it -- still ~1 000 times more fuzz per simulated period than a
#: host run sees.
CANGEN_ARGS = ("-g", "1", "-I", "r", "-L", "r", "-D", "r", "-n", "10000", "-v")


def parse_cangen(text: str) -> Counter[tuple[int, bytes]]:
    """(ID, data) of every frame ``cangen -v`` printed (``  vcan0  123#11.22.33`` lines)."""
    out: Counter[tuple[int, bytes]] = Counter()
    for line in text.splitlines():
        token = next((t for t in line.split() if "#" in t), None)
        if token is None:
            continue
        ident, _, data = token.partition("#")
        out[(int(ident, 16), bytes.fromhex(data.replace(".", "")))] += 1
    return out


@contextlib.contextmanager
def cangen(ctx: BenchContext, out: Path) -> Iterator[None]:
    """Run ``cangen`` on the bench's channel while the bench runs; its frames go to ``out``."""
    exe = shutil.which("cangen")
    if exe is None:
        pytest.fail("can-utils' cangen is not installed (scripts/vm/setup.sh installs it)")
    with out.open("w") as fh:
        proc = subprocess.Popen([exe, ctx.channel, *CANGEN_ARGS], stdout=fh)
        try:
            time.sleep(0.2)
            assert proc.poll() is None, f"cangen exited with {proc.returncode}"
            yield
        finally:
            proc.send_signal(signal.SIGINT)  # cangen flushes its -v output on SIGINT
            try:
                proc.wait(10.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def passes_e2e(fuzz: Counter[tuple[int, bytes]]) -> list[tuple[int, bytes]]:
    """The random frames that a node would accept as ours: our ID, our length, a good CRC.

    CRC8 lets 1 in 256 random payloads through (the residual error rate of the E2E profile,
    docs/faults.md); the alive-counter check catches most of those, but not all.  Such a frame
    is a real (if rare) corruption of the run, not a bench fault, so the equality with the
    clean run is only promised for fuzz that contains none.
    """
    codec = Codec()
    out = []
    for ident, data in fuzz:
        frame = can.Message(arbitration_id=ident, data=data, is_extended_id=False)
        try:
            msg = codec.decode(frame)
        except (HilbenchError, ValueError):
            continue
        e2e = getattr(msg, "e2e", None)
        if msg is not None and (e2e is None or e2e.crc_ok):
            out.append((ident, data))
    return out


def _metrics_without_bus(m: dict[str, object]) -> str:
    return json.dumps({k: v for k, v in m.items() if k != "bus"}, sort_keys=True)


@pytest.mark.timeout(1800)  # two to four bench runs and a 1 kHz flood, at VM speed
def test_lockstep_run_under_cangen_equals_the_clean_run(tmp_path: Path) -> None:
    path = scenario_file(tmp_path, duration=1.0)
    clean = run_bench(  # lockstep gives the same on every bus (tests/nodes); virtual is cheapest
        load_scenario(path),
        out_dir=tmp_path / "clean",
        base_dir=tmp_path,
        interface="virtual",
        include_timing=False,
    )
    for attempt in range(3):  # cangen is not seeded: draw again if CRC8 let one through
        sent = tmp_path / f"cangen-{attempt}.txt"
        fuzzed = run_bench(
            load_scenario(path),
            out_dir=tmp_path / f"fuzzed-{attempt}",
            base_dir=tmp_path,
            interface="socketcan",
            channel="vcan0",
            include_timing=False,
            ready_timeout_s=600.0,
            sidecar=lambda ctx, sent=sent: cangen(ctx, sent),  # type: ignore[misc]
        )
        fuzz = parse_cangen(sent.read_text())
        slipped = passes_e2e(fuzz)
        if not slipped:
            break
        print(f"attempt {attempt}: {len(slipped)} random frame(s) with a valid CRC: {slipped}")
    assert not slipped, f"three fuzz draws in a row held frames with a valid CRC8: {slipped}"
    assert sum(fuzz.values()) > 100, "cangen sent too little to be a test"
    assert (fuzzed.out_dir / "trace.csv").read_bytes() == (clean.out_dir / "trace.csv").read_bytes()
    assert _metrics_without_bus(fuzzed.metrics) == _metrics_without_bus(clean.metrics)
    bus = fuzzed.metrics["bus"]
    assert isinstance(bus, dict) and bus["foreign_frames"] > 0
    assert assert_nothing_lost(fuzzed.out_dir, fuzzed.node_stats, exclude=fuzz) == 3


@pytest.mark.timeout(900)
def test_realtime_run_survives_cangen(tmp_path: Path) -> None:
    path = scenario_file(tmp_path, clock="realtime", dilation=20.0, duration=1.0)
    sent = tmp_path / "cangen.txt"
    res = run_bench(
        load_scenario(path),
        out_dir=tmp_path / "run",
        base_dir=tmp_path,
        interface="socketcan",
        channel="vcan0",
        ready_timeout_s=600.0,
        sidecar=lambda ctx: cangen(ctx, sent),
    )
    fuzz = parse_cangen(sent.read_text())
    assert sum(fuzz.values()) > 100
    assert res.metrics["complete"] is True
    assert int(res.metrics["samples"]) >= 45  # type: ignore[call-overload]
    assert assert_nothing_lost(res.out_dir, res.node_stats, exclude=fuzz) == 3


def test_parse_cangen_reads_both_output_styles() -> None:
    got = parse_cangen("  vcan0  1A3#11.22.33\n  vcan0  7FF#\n  vcan0  001#0A0B\n")
    assert got == Counter({(0x1A3, b"\x11\x22\x33"): 1, (0x7FF, b""): 1, (0x001, b"\x0a\x0b"): 1})
