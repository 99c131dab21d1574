"""The compiled kernels (the ``fast`` extra) and the pure-Python install run the same closed
loop: metrics agree to rounding, and without numba everything still runs."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from tests.helpers import ROOT

CODE = """
import json, sys
{block}
from hilbench import kernels
from hilbench.scenario.load import load_scenario
from hilbench.sim.runner import simulate
m = simulate(load_scenario(sys.argv[1]), include_timing=False).metrics
print(json.dumps({{"kernels": kernels.kind(), "metrics": m}}))
"""
BLOCK = "sys.modules['numba'] = None  # as if the fast extra were not installed"


def _run(scenario: str, *, without_numba: bool) -> dict[str, object]:
    code = CODE.format(block=BLOCK if without_numba else "")
    out = subprocess.run(
        [sys.executable, "-c", code, str(ROOT / "scenarios" / scenario)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
        check=True,
    )
    result: dict[str, object] = json.loads(out.stdout.strip().splitlines()[-1])
    return result


@pytest.mark.slow
@pytest.mark.parametrize("scenario", ["paper-dlc-120.yaml", "followable-dlc-80.yaml"])
def test_pure_python_and_compiled_runs_agree(scenario: str) -> None:
    pytest.importorskip("numba", reason="the compiled side needs the fast extra")
    fast = _run(scenario, without_numba=False)
    slow = _run(scenario, without_numba=True)
    assert str(fast["kernels"]).startswith("numba") and slow["kernels"] == "python"
    fm, sm = fast["metrics"], slow["metrics"]
    assert isinstance(fm, dict) and isinstance(sm, dict)
    for key in ("tracking_error_m", "yaw_rate_error_rad_s", "sideslip_error_rad"):
        for stat in ("mean", "peak"):
            a, b = fm[key][stat], sm[key][stat]
            assert a == pytest.approx(b, rel=1e-6, abs=1e-9), (key, stat)
    assert fm["solver_failures"] == sm["solver_failures"] == 0
    assert fm["samples"] == sm["samples"]
