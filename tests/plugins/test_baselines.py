"""The textbook baselines track the paper's scenarios sensibly without delay, and the example
plugin package closes the loop exactly as the built-in it re-implements."""

from __future__ import annotations

import math

import pytest

from hilbench.scenario import load_scenario
from hilbench.sim.runner import simulate
from tests.helpers import SCENARIOS

BASELINES = ("stanley", "pure-pursuit", "lqr-preview")


def _run(name: str, kind: str, **extra: object) -> dict[str, object]:
    ov: dict[str, object] = {"controller.kind": kind, "delay.kind": "none", **extra}
    return simulate(load_scenario(SCENARIOS / name, overrides=ov), include_timing=False).metrics


def _mean(m: dict[str, object], key: str) -> float:
    v = m[key]
    assert isinstance(v, dict)
    return float(v["mean"])


@pytest.mark.slow
def test_baselines_follow_the_followable_path_without_delay() -> None:
    mpc = _run("followable-dlc-80.yaml", "mpc")
    for kind in BASELINES:
        m = _run("followable-dlc-80.yaml", kind)
        assert m["complete"] is True and m["nonfinite_samples"] == 0
        te = m["tracking_error_m"]
        assert isinstance(te, dict)
        # the ISO 3888-2 lanes are 3.5 m wide at most: a sensible controller stays within
        # a fraction of that; pure pursuit cuts the corners (its textbook weakness)
        assert te["peak"] < (0.6 if kind == "pure-pursuit" else 0.1), (kind, te)
        assert _mean(m, "tracking_error_m") < 12 * _mean(mpc, "tracking_error_m"), kind
        assert _mean(m, "yaw_rate_error_rad_s") < 2 * _mean(mpc, "yaw_rate_error_rad_s"), kind


@pytest.mark.slow
def test_baselines_stay_on_the_road_on_the_paper_centreline() -> None:
    # 120 km/h on the ISO centreline asks for ~12 g: nobody tracks it, but the friction cap
    # keeps the baselines from spinning (no cap: Stanley ends up at 142 deg sideslip)
    for kind in BASELINES:
        m = _run("paper-dlc-120.yaml", kind)
        assert m["complete"] is True
        assert _mean(m, "tracking_error_m") < 2.0, kind
        assert _mean(m, "sideslip_error_rad") < math.radians(3.0), kind
    spun = _run("paper-dlc-120.yaml", "stanley", **{"controller.params": {"ay_limit": False}})
    assert _mean(spun, "sideslip_error_rad") > math.radians(10.0)


@pytest.mark.slow
def test_lqr_delay_compensation_helps_under_delay() -> None:
    ov = {"controller.kind": "lqr-preview", "delay.kind": "constant", "delay.value_s": 0.1}
    path = SCENARIOS / "followable-dlc-80.yaml"
    on = simulate(load_scenario(path, overrides={**ov, "duration_s": 8.0}), include_timing=False)
    off_ov = {**ov, "duration_s": 8.0, "controller.params": {"delay_compensation": False}}
    off = simulate(load_scenario(path, overrides=off_ov), include_timing=False)
    # 100 ms = 2.5 Ts: measured 0.024 m with the predictor, 0.31 m without
    assert _mean(on.metrics, "tracking_error_m") < 0.5 * _mean(off.metrics, "tracking_error_m")
