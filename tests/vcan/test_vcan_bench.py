"""The bench on real vcan0, with can-utils as an independent witness."""

from __future__ import annotations

import shutil
import subprocess
import sys
import threading
from pathlib import Path

import can
import pytest

from hilbench.bus.codec import DEFAULT_DBC
from hilbench.bus.factory import enlarge_socket_rcvbuf
from hilbench.scenario import load_scenario
from hilbench.sim.runner import simulate
from tests.helpers import PAPER
from tests.vcan_run import ReadmeRun as Recorded

QUANT_BOUND_M = 5e-5  # as tests/nodes/test_bench_vs_sim.py (derivation there)


def _frames(path: Path) -> list[tuple[int, bytes, bool]]:
    return [(m.arbitration_id, bytes(m.data), m.is_fd) for m in can.CanutilsLogReader(str(path))]


def _unstamped(path: Path) -> list[str]:
    return [line.split(" ", 1)[1] for line in path.read_text(encoding="ascii").splitlines()]


def test_candump_and_bus_log_hold_the_same_frames(paper_run: Recorded) -> None:
    ours = _frames(paper_run.result.out_dir / "bus.log")
    theirs = _frames(paper_run.candump_log)
    assert len(ours) > 1000
    assert theirs == ours
    # and the same text: a diff of the two logs differs only in the stamps (FD flags ##5)
    assert _unstamped(paper_run.candump_log) == _unstamped(paper_run.result.out_dir / "bus.log")


def test_metrics_equal_the_in_process_simulation(paper_run: Recorded, tmp_path: Path) -> None:
    sim = simulate(
        load_scenario(PAPER), base_dir=PAPER.parent, out_dir=tmp_path, bus_quantisation=True
    ).metrics
    bm = paper_run.result.metrics
    assert bm["samples"] == sim["samples"]
    assert bm["overwritten_commands"] == sim["overwritten_commands"]
    te_b = bm["tracking_error_m"]["mean"]  # type: ignore[index]
    te_s = sim["tracking_error_m"]["mean"]  # type: ignore[index]
    assert abs(te_b - te_s) <= QUANT_BOUND_M
    assert paper_run.result.metrics["tau_recovery"]["max_abs_error_s"] <= 1e-6  # type: ignore[index]


def test_canplayer_replays_every_frame(paper_run: Recorded) -> None:
    log = paper_run.result.out_dir / "bus.log"
    n = len(log.read_text().splitlines())
    got: list[can.Message] = []
    with can.Bus(interface="socketcan", channel="vcan0", fd=True) as bus:
        # the listener may be descheduled while canplayer plays at 1 ms gaps: a receive buffer
        # that holds the whole log (forced past rmem_max) means the kernel never drops a frame
        # for it (default buffer: 163 of 5389 frames lost on a loaded host)
        granted = enlarge_socket_rcvbuf(bus.socket, 32 << 20)  # type: ignore[attr-defined]
        assert granted >= 16 << 20, granted
        done = threading.Event()

        def listen() -> None:
            while not done.is_set():
                m = bus.recv(0.2)
                if m is not None:
                    got.append(m)

        t = threading.Thread(target=listen, daemon=True)
        t.start()
        subprocess.run(["canplayer", "-I", str(log), "-g", "1"], check=True, timeout=600)
        deadline = 50
        while len(got) < n and deadline:
            deadline -= 1
            threading.Event().wait(0.2)
        done.set()
        t.join(2)
    assert [(m.arbitration_id, bytes(m.data)) for m in got] == [(a, d) for a, d, _ in _frames(log)]


def _ids(lines: list[str]) -> set[str]:
    """The frame ids of candump -L lines ``(stamp) vcan0 ID#DATA`` (or ``ID##FDATA``)."""
    return {ln.split()[2].split("#")[0] for ln in lines}


def test_log2asc_and_cantools_decode_read_the_log(paper_run: Recorded, tmp_path: Path) -> None:
    log = paper_run.candump_log
    if shutil.which("log2asc") is None:
        pytest.fail("can-utils' log2asc is not installed")
    asc = tmp_path / "bus.asc"
    subprocess.run(["log2asc", "-I", str(log), "-O", str(asc), "vcan0"], check=True, timeout=120)
    n = len(log.read_text().splitlines())
    body = [ln for ln in asc.read_text().splitlines() if ln.strip()[:1].isdigit()]
    assert len(body) == n
    # cantools decode reads our log lines: the first 1500 (~130 periods, every message kind;
    # the whole log would cost a minute more of the emulated guest and check nothing new)
    lines = log.read_text().splitlines()
    head = lines[:1500]
    assert _ids(head) == _ids(lines)  # every frame id of the run is in the part decoded
    out = subprocess.run(
        [sys.executable, "-m", "cantools", "decode", str(DEFAULT_DBC)],
        input="\n".join(head) + "\n",
        capture_output=True,
        text=True,
        check=True,
        timeout=600,
    ).stdout
    assert out.count("::") == len(head)
    assert "Unknown frame id" not in out
