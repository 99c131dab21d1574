"""Bench fixtures: run the paper's scenario once per (interface, seed) and share the result."""

from __future__ import annotations

from pathlib import Path

import pytest

from hilbench.bus.netns import netns_available
from hilbench.nodes import BenchResult, run_bench
from hilbench.scenario import Scenario, load_scenario
from hilbench.sim.runner import SimResult, simulate

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "scenarios" / "paper-dlc-120.yaml"

_bench: dict[tuple[str, int, str], BenchResult] = {}
_sim: dict[tuple[int, bool], SimResult] = {}


def paper(seed: int) -> Scenario:
    return load_scenario(PAPER, overrides={"seed": seed})


def interfaces() -> list[str]:
    ok, _ = netns_available()
    return ["virtual", "udp-netns"] if ok else ["virtual"]


@pytest.fixture(scope="session")
def bench_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("bench")


def bench_run(base: Path, interface: str, seed: int, tag: str = "a") -> BenchResult:
    key = (interface, seed, tag)
    if key not in _bench:
        _bench[key] = run_bench(
            paper(seed),
            out_dir=base / f"{interface}-{seed}-{tag}",
            base_dir=PAPER.parent,
            interface=interface,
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
