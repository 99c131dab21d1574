"""scripts/bench_network.py: the restbus it runs is the scenario's own ``kind: load`` item, and
it offers the share of the bus the benchmark names."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

from hilbench.network.medium import BusMedium
from hilbench.network.plan import check_network

ROOT = Path(__file__).resolve().parents[2]


def test_the_benchmark_restbus_offers_its_load() -> None:
    spec = importlib.util.spec_from_file_location(
        "bench_network", ROOT / "scripts" / "bench_network.py"
    )
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules["bench_network"] = mod
    spec.loader.exec_module(mod)
    scn = mod._scenario(True, 0.6, 2.0)
    assert [item.kind for item in scn.bus.restbus] == ["load"]
    assert mod._scenario(False, 0.6, 2.0).bus.timing is None
    sources = check_network(scn, mod.PAPER.parent)
    medium = BusMedium(500_000)
    for src in sources:
        for f in src.frames_until(2.0):
            medium.submit(f, quiet=True)
    medium.deliveries_until(2.0)
    loads = medium.drain_windows()
    assert len(loads) == 20
    assert sum(loads) / len(loads) == pytest.approx(0.6, abs=0.01)
