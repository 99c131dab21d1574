"""Bench fixtures: run the paper's scenario once per (interface, seed) and share the result."""

from __future__ import annotations

from pathlib import Path

import pytest

from hilbench.nodes import BenchResult, run_bench
from hilbench.scenario import Scenario, load_scenario
from hilbench.sim.runner import SimResult, simulate
from tests.helpers import PAPER, interfaces
from tests.vcan_run import readme_run

_bench: dict[tuple[str, int, str], BenchResult] = {}
_sim: dict[tuple[int, bool], SimResult] = {}


def paper(seed: int) -> Scenario:
    return load_scenario(PAPER, overrides={"seed": seed})


def bench_cases(seeds: list[int]) -> list[object]:
    """(interface, seed) pairs: every seed on the host buses, the first on socketcan (each
    socketcan run costs minutes inside the VM)."""
    cases: list[object] = []
    for iface in interfaces(socketcan=True):
        if isinstance(iface, str):
            cases += [(iface, s) for s in seeds]
        else:
            cases.append(pytest.param("socketcan", seeds[0], marks=pytest.mark.vcan))
    return cases


@pytest.fixture(scope="session")
def bench_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("bench")


def bench_run(base: Path, interface: str, seed: int, tag: str = "a") -> BenchResult:
    key = (interface, seed, tag)
    if interface == "socketcan" and seed == 1 and tag == "a":
        # the paper's own seed on vcan0: the README's run, shared with tests/vcan (minutes in
        # the VM each; tests/vcan_run.py)
        return readme_run(base / "readme-run").result
    if key not in _bench:
        _bench[key] = run_bench(
            paper(seed),
            out_dir=base / f"{interface}-{seed}-{tag}",
            base_dir=PAPER.parent,
            interface=interface,
            ready_timeout_s=600.0,
        )
    return _bench[key]


def sim_run(base: Path, seed: int, quantised: bool) -> SimResult:
    key = (seed, quantised)
    if key not in _sim:
        _sim[key] = simulate(
            paper(seed),
            base_dir=PAPER.parent,
            out_dir=base / f"sim-{seed}-{int(quantised)}",
            bus_quantisation=quantised,
        )
    return _sim[key]
