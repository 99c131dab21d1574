"""The launcher's readiness wait: patient with nodes that make progress, quick with stuck ones."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from functools import partial

import pytest

from hilbench.nodes.readiness import READY_STALL_S, READY_TIMEOUT_S, ReadyWatch, cpu_seconds


class _Clock:
    def __init__(self) -> None:
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t


def test_a_node_whose_cpu_time_grows_is_waited_for_past_the_stall_time() -> None:
    clock, cpu = _Clock(), {"vcu": 0.0, "plant": 0.0}
    probes = {r: partial(cpu.__getitem__, r) for r in cpu}
    watch = ReadyWatch(probes, timeout_s=600, stall_s=30, clock=clock)
    for _ in range(20):  # 200 s of start-up, 10 s of CPU each 10 s: a slow, busy host
        clock.t += 10
        cpu["vcu"] += 10
        cpu["plant"] += 10
        assert watch.stalled(["vcu", "plant"]) is None
    clock.t += 29  # the plant stops moving (READY lines are the launcher's business)
    cpu["vcu"] += 1
    assert watch.stalled(["vcu", "plant"]) is None
    clock.t += 1
    who, why = watch.stalled(["vcu", "plant"])  # type: ignore[misc]
    assert who == "plant"
    assert why.startswith("no progress for 30 s (230 s after start, 200.0 s of CPU used")


def test_output_counts_as_progress_and_the_bound_holds() -> None:
    clock = _Clock()
    watch = ReadyWatch({"gateway": lambda: None}, timeout_s=100, stall_s=30, clock=clock)
    for _ in range(9):
        clock.t += 10
        watch.saw_output("gateway")
        assert watch.stalled(["gateway"]) is None
    clock.t += 10
    who, why = watch.stalled(["gateway"])  # type: ignore[misc]
    assert who == "gateway" and "still starting after 100 s" in why and "--ready-timeout" in why


def test_without_cpu_time_the_stall_time_is_a_plain_timeout() -> None:
    clock = _Clock()
    watch = ReadyWatch({"vcu": lambda: None}, timeout_s=600, stall_s=30, clock=clock)
    clock.t += 29.9
    assert watch.stalled(["vcu"]) is None
    clock.t += 0.1
    assert watch.stalled(["vcu"]) is not None
    assert watch.left_s() == 570.0


def test_defaults_are_generous() -> None:
    assert READY_TIMEOUT_S >= 300 and READY_STALL_S >= 20


def test_cpu_seconds_reads_proc() -> None:
    me = cpu_seconds(os.getpid())
    assert me is not None and me > 0
    end = time.process_time() + 0.3
    while time.process_time() < end:
        pass
    after = cpu_seconds(os.getpid())
    assert after is not None and after >= me + 0.2
    proc = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        time.sleep(0.5)
        idle = cpu_seconds(proc.pid)
        time.sleep(0.5)
        assert idle is not None and cpu_seconds(proc.pid) == idle  # asleep: flat
    finally:
        proc.kill()
        proc.wait()
    assert cpu_seconds(proc.pid) is None  # reaped: gone


@pytest.mark.slow
def test_node_entry_point_skips_asammdf_and_scipy_special() -> None:
    code = (
        "import sys, hilbench.node_main; "
        "print(sys.modules.get('asammdf') is None, 'pandas' in sys.modules, "
        "'scipy.special' in sys.modules, 'can' in sys.modules)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout.split()
    assert out == ["True", "False", "False", "True"]
