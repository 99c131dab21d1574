"""The vcan tier: tests that need a real SocketCAN vcan0 (run inside the VM by scripts/test.sh,
or on any Linux machine with vcan: see README)."""

from __future__ import annotations

import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest

from hilbench.nodes import BenchResult, run_bench
from hilbench.scenario import load_scenario
from tests.helpers import HAVE_VCAN, PAPER

WHY = (
    "no vcan0 on this machine: run the vcan tier in the VM (bash scripts/test.sh) or create "
    "vcan0 (sudo modprobe vcan; sudo ip link add dev vcan0 type vcan; "
    "sudo ip link set vcan0 mtu 72 up)"
)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        if item.path.is_relative_to(Path(__file__).parent):
            item.add_marker(pytest.mark.vcan)
            if not HAVE_VCAN:
                item.add_marker(pytest.mark.skip(reason=WHY))


@pytest.fixture(scope="session")
def bench_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("vcan-bench")


class Recorded:
    def __init__(self, result: BenchResult, candump_log: Path) -> None:
        self.result = result
        self.candump_log = candump_log


_cache: dict[str, Recorded] = {}


@pytest.fixture(scope="session")
def paper_run(bench_dir: Path) -> Recorded:
    """The paper's scenario, lockstep, three processes on vcan0, with candump recording."""
    if "paper" in _cache:
        return _cache["paper"]
    if shutil.which("candump") is None:
        pytest.fail("can-utils' candump is not installed (scripts/vm/setup.sh installs it)")
    out = bench_dir / "paper"
    out.mkdir()
    log = out / "candump.log"
    with log.open("w") as fh:
        dump = subprocess.Popen(["candump", "-L", "vcan0"], stdout=fh)
        time.sleep(0.5)
        try:
            res = run_bench(
                load_scenario(PAPER),
                out_dir=out,
                base_dir=PAPER.parent,
                interface="socketcan",
                channel="vcan0",
                ready_timeout_s=600.0,
            )
        finally:
            time.sleep(0.5)
            dump.send_signal(signal.SIGINT)
            dump.wait(10)
    _cache["paper"] = Recorded(res, log)
    return _cache["paper"]
