"""Same bytes out: every shipped scenario, in sim and on the lockstep bench, writes exactly the
files recorded in tests/golden (bus.log, trace.csv, vcu.csv byte for byte; metrics.json equal
apart from its wall-clock fields).  A refactor that changes an output fails here; a change that
means to change outputs regenerates the digests (``python scripts/golden.py --write``) and says
so in its commit."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path
from types import ModuleType

import pytest

from tests.helpers import ROOT


def _golden() -> ModuleType:
    spec = importlib.util.spec_from_file_location("golden", ROOT / "scripts" / "golden.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules["golden"] = mod
    spec.loader.exec_module(mod)
    return mod


def _kernels() -> list[str]:
    modes = ["python"]
    if importlib.util.find_spec("numba") is not None:
        modes.append("numba")
    return modes


def test_golden_covers_every_shipped_scenario() -> None:
    g = _golden()
    names = {p.stem for p in g.shipped()}
    assert len(names) >= 9
    for kernels in ("python", "numba"):
        want = json.loads(g.golden_path(kernels).read_text())
        assert set(want) == names, kernels
        for entry in want.values():
            assert entry["run"]["bus.log"] and entry["sim"]["trace.csv"]
            assert entry["run"]["metrics"]["complete"] is True


def test_strip_wall_removes_only_wall_clock_fields() -> None:
    g = _golden()
    m = {"solver_ms": {"p50": 1.0}, "samples": 3, "bus": {"nodes": {"plant": {"run_wall_s": 2}}}}
    assert g.strip_wall(m) == {"samples": 3, "bus": {"nodes": {"plant": {}}}}
    assert g.differences(
        {"a": {"sim": {"x": 1}, "run": {}}}, {"a": {"sim": {"x": 2}, "run": {}}}
    ) == ["a sim: x differs"]


@pytest.mark.slow
@pytest.mark.parametrize("kernels", _kernels())
def test_every_shipped_scenario_writes_the_golden_bytes(tmp_path: Path, kernels: str) -> None:
    g = _golden()
    got = g.collect(kernels, tmp_path)
    want = json.loads(g.golden_path(kernels).read_text())
    diff = g.differences(want, got)
    assert not diff, "outputs changed:\n" + "\n".join(diff)
