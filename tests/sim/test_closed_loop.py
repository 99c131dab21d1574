"""Closed-loop results of the in-process simulation (MPC baseline; issue: closed-loop core)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from hilbench.cli.app import app
from hilbench.scenario import load_scenario
from hilbench.sim.runner import simulate
from tests.helpers import SCENARIOS


def _run(name: str, **overrides: object) -> dict[str, object]:
    scn = load_scenario(SCENARIOS / f"{name}.yaml", overrides=dict(overrides))
    return simulate(scn, base_dir=SCENARIOS, include_timing=False).metrics


def _te(m: dict[str, object], key: str = "mean") -> float:
    v = m["tracking_error_m"]
    assert isinstance(v, dict)
    return float(v[key])


def test_mpc_tracks_the_followable_path_at_80_kmh() -> None:
    m = _run("followable-dlc-80")
    assert _te(m, "peak") < 0.3
    assert m["solver_failures"] == 0


def test_mpc_on_the_papers_centreline_is_finite_and_bounded(tmp_path: Path) -> None:
    scn = load_scenario(SCENARIOS / "paper-dlc-120-nodelay.yaml")
    res = simulate(scn, base_dir=SCENARIOS, out_dir=tmp_path, include_timing=False)
    m = res.metrics
    for key in ("tracking_error_m", "yaw_rate_error_rad_s", "sideslip_error_rad"):
        v = m[key]
        assert isinstance(v, dict)
        assert all(math.isfinite(float(v[f])) for f in ("mean", "peak", "rms"))
    # the centreline asks ~12 g: metres of error are physics, but the car stays controlled
    assert _te(m, "peak") < 10.0
    data = np.genfromtxt(tmp_path / "trace.csv", delimiter=",", names=True)
    assert np.max(np.abs(np.arctan2(data["vy"], data["vx"]))) < math.radians(12)
    assert np.min(data["vx"]) > 0.9 * 120 / 3.6


@pytest.mark.slow
@pytest.mark.parametrize(("name", "factor"), [("followable-dlc-80", 5.0)])
def test_delay_peak_3ts_is_clearly_worse_than_ts(name: str, factor: float) -> None:
    """The paper's Section III: mean tracking error at Gaussian peak 3 Ts vs peak Ts."""
    te = {
        peak: np.mean(
            [
                _te(_run(name, **{"delay.kind": "gaussian", "delay.peak_ts": peak, "seed": s}))
                for s in range(3)
            ]
        )
        for peak in (1, 3)
    }
    assert te[3] > factor * te[1]


def test_same_seed_same_bytes(tmp_path: Path) -> None:
    runner = CliRunner()
    outs = []
    for i in range(2):
        out = tmp_path / f"run{i}"
        res = runner.invoke(
            app,
            [
                "sim",
                str(SCENARIOS / "paper-dlc-120.yaml"),
                "--out",
                str(out),
                "--reproducible",
                "--quiet",
            ],
        )
        assert res.exit_code == 0, res.output
        outs.append(out)
    for f in ("metrics.json", "trace.csv", "scenario.yaml"):
        assert (outs[0] / f).read_bytes() == (outs[1] / f).read_bytes(), f
    assert b'"p99": null' in (outs[0] / "metrics.json").read_bytes()


def test_different_seed_different_delays(tmp_path: Path) -> None:
    a = _run("paper-dlc-120", seed=1)
    b = _run("paper-dlc-120", seed=2)
    assert a["delay_s"] != b["delay_s"]
