"""Fuzz: random frames at 1 kHz on the bench's bus (like ``cangen -g 1 -I r -L r -D r``).

No node crashes, the lockstep clock is not disturbed, and a lockstep run gives the clean
run's trace and metrics; the recorder logs the fuzz frames and the decoder ignores them.
"""

from __future__ import annotations

import contextlib
import json
import subprocess
import sys
import time
from collections import Counter
from collections.abc import Iterator
from pathlib import Path

import pytest

from hilbench.bus import ClockAck, ClockTick, Codec, NodeId, TickPhase, open_bus
from hilbench.faults.fuzz import Fuzzer, fuzzing
from hilbench.nodes import BenchContext, run_bench
from hilbench.scenario import load_scenario
from tests.helpers import assert_nothing_lost, fuzz_frames, interfaces, scenario_file

from .conftest import FaultTable

SEED = 7


def test_fuzzer_is_seeded_and_like_cangen() -> None:
    a = [Fuzzer(None, seed=SEED).frame() for _ in range(1)]
    fa, fb = Fuzzer(None, seed=SEED), Fuzzer(None, seed=SEED)
    one = [fa.frame() for _ in range(5000)]
    two = [fb.frame() for _ in range(5000)]
    assert [(m.arbitration_id, bytes(m.data)) for m in one] == [
        (m.arbitration_id, bytes(m.data)) for m in two
    ]
    assert a[0].arbitration_id == one[0].arbitration_id
    assert {len(m.data) for m in one} == set(range(9))
    assert max(m.arbitration_id for m in one) <= 0x7FF and not any(m.is_fd for m in one)
    ours = {m.frame_id for m in Codec().database.messages}
    assert any(m.arbitration_id in ours for m in one)  # it does hit our IDs


@contextlib.contextmanager
def fuzz_sidecar(ctx: BenchContext, log: Path) -> Iterator[None]:
    """The fuzzer beside the bench: a thread on ``virtual``, a process in the namespace."""
    if ctx.interface == "virtual":
        bus = open_bus("virtual", ctx.channel)
        try:
            with fuzzing(bus, seed=SEED, log_path=log):
                yield
        finally:
            bus.shutdown()
        return
    cmd = [*ctx.prefix, sys.executable, "-m", "hilbench.faults.fuzz", "-i", ctx.interface]
    cmd += ["-c", ctx.channel, "--seed", str(SEED), "--log", str(log)]
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)
    try:
        end = time.monotonic() + 30.0
        while time.monotonic() < end and proc.poll() is None:
            if log.exists() and log.stat().st_size > 2000:
                break
            time.sleep(0.05)
        assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
        yield
    finally:
        proc.terminate()
        proc.wait(10.0)


#: simulated seconds of the lockstep fuzz runs: long enough that a 1 kHz fuzzer gets a few
#: hundred frames into a run that goes ~10x real time
FUZZ_RUN_S = 5.0


def _metrics_without_bus(m: dict[str, object]) -> str:
    keep = {k: v for k, v in m.items() if k != "bus"}
    return json.dumps(keep, sort_keys=True)


@pytest.fixture(scope="module")
def clean_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, object]]:
    tmp = tmp_path_factory.mktemp("clean")
    path = scenario_file(tmp, duration=FUZZ_RUN_S)
    res = run_bench(
        load_scenario(path),
        out_dir=tmp / "run",
        base_dir=tmp,
        interface="virtual",
        include_timing=False,
    )
    return res.out_dir, res.metrics


@pytest.mark.slow
@pytest.mark.parametrize("interface", interfaces())
def test_lockstep_run_under_fuzz_equals_the_clean_run(
    tmp_path: Path,
    interface: str,
    clean_run: tuple[Path, dict[str, object]],
    fault_table: FaultTable,
) -> None:
    path = scenario_file(tmp_path, duration=FUZZ_RUN_S)
    log = tmp_path / "fuzz.log"
    res = run_bench(
        load_scenario(path),
        out_dir=tmp_path / "run",
        base_dir=tmp_path,
        interface=interface,
        include_timing=False,
        sidecar=lambda ctx: fuzz_sidecar(ctx, log),
    )
    clean_dir, clean_metrics = clean_run
    assert (res.out_dir / "trace.csv").read_bytes() == (clean_dir / "trace.csv").read_bytes()
    assert _metrics_without_bus(res.metrics) == _metrics_without_bus(clean_metrics)
    fuzz = fuzz_frames(log)
    logged = Counter(fuzz_frames(res.out_dir / "bus.log"))
    in_log = sum((fuzz & logged).values())
    assert in_log > 200  # the recorder logged the fuzz frames ...
    bus = res.metrics["bus"]
    assert isinstance(bus, dict) and bus["foreign_frames"] > 0  # ... the decoder ignored them
    assert assert_nothing_lost(res.out_dir, res.node_stats, exclude=fuzz) == 3
    fault_table.record(
        "fuzz (lockstep)",
        f"random frames at 1 kHz on {interface}",
        "trace.csv and metrics identical to the clean run; fuzz frames logged and ignored; "
        "nothing lost",
    )


@pytest.mark.slow
@pytest.mark.parametrize("interface", interfaces())
def test_realtime_run_survives_fuzz(
    tmp_path: Path, interface: str, fault_table: FaultTable
) -> None:
    path = scenario_file(tmp_path, clock="realtime", dilation=2.0, duration=1.5)
    log = tmp_path / "fuzz.log"
    res = run_bench(
        load_scenario(path),
        out_dir=tmp_path / "run",
        base_dir=tmp_path,
        interface=interface,
        sidecar=lambda ctx: fuzz_sidecar(ctx, log),
    )
    assert res.metrics["complete"] is True
    assert int(res.metrics["samples"]) >= 70  # type: ignore[call-overload]
    fuzz = fuzz_frames(log)
    assert assert_nothing_lost(res.out_dir, res.node_stats, exclude=fuzz) == 3
    fault_table.record(
        "fuzz (realtime)",
        f"random frames at 1 kHz on {interface}",
        "no node crashed, run complete; nothing lost",
    )


def _stray_clock(
    ctx: BenchContext, sent: Counter[tuple[int, bytes]]
) -> contextlib.AbstractContextManager[object]:
    """Forged clock frames with valid CRCs but wrong tick indices, at 500 Hz."""

    @contextlib.contextmanager
    def forge() -> Iterator[None]:
        import threading

        bus = open_bus("virtual", ctx.channel)
        codec = Codec()
        stop = threading.Event()

        def loop() -> None:
            k = 10**6
            while not stop.wait(0.002):
                k += 1
                for msg in (
                    ClockTick(k, TickPhase.SAMPLE),
                    ClockTick(k, TickPhase.STOP),
                    ClockAck(NodeId.VCU, k),
                    ClockAck(NodeId.GW, k),
                ):
                    frame = codec.encode(msg)
                    bus.send(frame)
                    sent[(frame.arbitration_id, bytes(frame.data))] += 1

        t = threading.Thread(target=loop)
        t.start()
        try:
            yield
        finally:
            stop.set()
            t.join()
            bus.shutdown()

    return forge()


@pytest.mark.slow
def test_stray_clock_frames_do_not_disturb_lockstep(
    tmp_path: Path, clean_run: tuple[Path, dict[str, object]], fault_table: FaultTable
) -> None:
    path = scenario_file(tmp_path, duration=FUZZ_RUN_S)
    forged: Counter[tuple[int, bytes]] = Counter()
    res = run_bench(
        load_scenario(path),
        out_dir=tmp_path / "run",
        base_dir=tmp_path,
        interface="virtual",
        include_timing=False,
        sidecar=lambda ctx: _stray_clock(ctx, forged),
    )
    clean_dir, clean_metrics = clean_run
    assert (res.out_dir / "trace.csv").read_bytes() == (clean_dir / "trace.csv").read_bytes()
    assert _metrics_without_bus(res.metrics) == _metrics_without_bus(clean_metrics)
    assert sum(forged.values()) > 100
    assert assert_nothing_lost(res.out_dir, res.node_stats, exclude=forged) == 3
    fault_table.record(
        "stray clock frames",
        "valid-CRC CLK_Tick/CLK_Ack with wrong tick index at 500 Hz (bench, virtual)",
        "lockstep result identical to the clean run",
    )
