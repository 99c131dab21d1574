"""UM-AMPC against the baselines in closed loop (issue: UM-AMPC and AMPC)."""

from __future__ import annotations

import numpy as np
import pytest

from hilbench.core.cores import VcuCore
from hilbench.scenario import load_scenario
from hilbench.sim.runner import simulate
from tests.helpers import SCENARIOS


def _te(name: str, **ov: object) -> float:
    scn = load_scenario(SCENARIOS / f"{name}.yaml", overrides=dict(ov))
    m = simulate(scn, base_dir=SCENARIOS, include_timing=False).metrics["tracking_error_m"]
    assert isinstance(m, dict)
    return float(m["mean"])


@pytest.mark.slow
def test_no_delay_no_cost() -> None:
    """With zero delay UM-AMPC's mean tracking error is within 5 % of AMPC's."""
    for name in ("paper-dlc-120-nodelay", "followable-dlc-80"):
        um = _te(name, **{"controller.kind": "um-ampc"})
        am = _te(name, **{"controller.kind": "ampc"})
        assert abs(um - am) <= 0.05 * am, name


@pytest.mark.slow
def test_um_ampc_beats_mpc_and_ampc_under_random_delay() -> None:
    ov = {"delay.kind": "gaussian", "delay.peak_ts": 3}
    te = {
        k: np.mean(
            [_te("followable-dlc-80", **ov, seed=s, **{"controller.kind": k}) for s in range(2)]
        )
        for k in ("mpc", "ampc", "um-ampc")
    }
    assert te["um-ampc"] < 0.5 * te["ampc"] < 0.5 * te["mpc"]


@pytest.mark.slow
def test_delay_knowledge_comes_only_from_sbw_reports(monkeypatch: pytest.MonkeyPatch) -> None:
    """Withhold the SBW's reports: UM-AMPC then knows no delay and acts exactly like AMPC
    (the gateway's drawn delays are never an input of the controller)."""
    ov = {"delay.kind": "gaussian", "delay.peak_ts": 3, "seed": 1}
    with monkeypatch.context() as mp:
        mp.setattr(VcuCore, "on_arrival", lambda self, report: None)
        mp.setattr(VcuCore, "on_latch", lambda self, report: None)
        blind_um = _te("followable-dlc-80", **ov, **{"controller.kind": "um-ampc"})
        blind_am = _te("followable-dlc-80", **ov, **{"controller.kind": "ampc"})
    assert blind_um == blind_am
    seeing = _te("followable-dlc-80", **ov, **{"controller.kind": "um-ampc"})
    assert seeing < 0.5 * blind_um
