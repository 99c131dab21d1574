"""The default horizons keep AMPC and UM-AMPC adaptive (issue 26).

With the former default (``scaling: time``, clipped to 0.8 s) Eq. 8's 9.8-period intercept
(0.2 s) plus its speed term stayed under the 0.8 s floor until ~120 ms of delay estimate, so
AMPC's Np was MPC's 40 at 60 km/h and AMPC equalled MPC to the last digit.  ``scaling: base``
(the default) adds Eq. 8's terms to a base preview: the horizon follows speed, curvature and
the delay estimate at every Ts.
"""

from __future__ import annotations

import csv
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hilbench.scenario.controller import (
    DEFAULT_NP_S,
    HorizonConfig,
    adaptive_horizon,
    eq8_periods,
)
from hilbench.scenario.load import scenario_from_text
from hilbench.sim.runner import simulate

BASE = """
speed_kmh: 80.0
seed: 1
track: {kind: iso3888-followable}
delay: {kind: gaussian, peak_ts: 3}
"""


def test_base_is_the_default_and_its_floor_is_the_fixed_default() -> None:
    cfg = HorizonConfig()
    assert cfg.scaling == "base"
    assert cfg.preview_base_s == DEFAULT_NP_S


@settings(max_examples=200, deadline=None)
@given(
    vx=st.floats(0.5, 60.0),
    tau=st.floats(0.0, 0.2),
    ts=st.sampled_from([0.005, 0.01, 0.02, 0.05, 0.1]),
)
def test_base_preview_is_the_base_plus_eq8_terms(vx: float, tau: float, ts: float) -> None:
    cfg = HorizonConfig()
    np_, nc = adaptive_horizon(cfg, vx=vx, curvature=0.0, tau_s=tau, ts=ts)
    terms = eq8_periods(cfg, vx=vx, curvature=0.0, tau_s=tau) - cfg.b1 - cfg.b2 - cfg.b3
    want = min(max(cfg.preview_base_s + terms * cfg.ts_ref_s, 0.8), 1.6)
    lo, hi = round(0.8 / ts - 1e-9), round(1.6 / ts)
    assert abs(np_ * ts - want) <= ts / 2 + 1e-9 or np_ in (min(lo, 200), min(hi, 200))
    assert 1 <= nc <= np_
    # Nc = Np / n, but never past nc_max_s (0.2 s) of planned moves
    assert nc == min(round(np_ / cfg.n), max(1, round(0.2 / ts + 1e-9)))


def test_the_control_horizon_cap_is_a_field_of_base_only() -> None:
    kw = {"vx": 120 / 3.6, "curvature": 0.0, "tau_s": 0.06, "ts": 0.02}
    np_, nc = adaptive_horizon(HorizonConfig(), **kw)
    assert np_ > 44 and nc == 10  # Np / 4 would be 11 or more
    assert adaptive_horizon(HorizonConfig(nc_max_s=None), **kw) == (np_, round(np_ / 4))
    assert adaptive_horizon(HorizonConfig(nc_max_s=0.1), **kw) == (np_, 5)
    # time and paper keep their own rule, to the bit
    for scaling in ("time", "paper"):
        cfg = HorizonConfig(scaling=scaling, preview_min_s=1.2)
        got = adaptive_horizon(cfg, **kw)
        assert got[1] == max(1, min(got[0], round(got[0] / 4)))


@pytest.mark.slow
def test_um_ampc_beats_mpc_at_the_papers_point_with_the_default_horizons(
    tmp_path: Path,
) -> None:
    """The regression the cap mends: with Nc = Np / 4 alone, UM-AMPC's longer default preview
    (45-58 periods at 120 km/h under Gaussian peak 3 Ts) planned 11-14 moves, and it tracked
    13.8 cm against MPC's 21 cm; with Nc at most 0.2 s it tracks about 1 cm."""
    mpc, _ = _run("mpc", 120.0, 0.02, tmp_path)
    um, nps = _run("um-ampc", 120.0, 0.02, tmp_path)
    assert max(nps) > 44
    assert um < 0.2 * mpc and um < 0.03, (um, mpc)


@settings(max_examples=100, deadline=None)
@given(
    vx=st.floats(1.0, 50.0),
    tau=st.floats(0.0, 0.15),
    more=st.floats(0.005, 0.05),
    ts=st.sampled_from([0.01, 0.02, 0.05]),
)
def test_base_horizon_grows_with_delay_and_speed(
    vx: float, tau: float, more: float, ts: float
) -> None:
    cfg = HorizonConfig()
    a = adaptive_horizon(cfg, vx=vx, curvature=0.0, tau_s=tau, ts=ts)[0]
    assert adaptive_horizon(cfg, vx=vx, curvature=0.0, tau_s=tau + more, ts=ts)[0] >= a
    assert adaptive_horizon(cfg, vx=vx * 1.5, curvature=0.0, tau_s=tau, ts=ts)[0] >= a


def test_at_60_kmh_a_delay_changes_the_horizon() -> None:
    """The held-out degeneracy: Np 40 at 60 km/h whatever the delay."""
    cfg = HorizonConfig()
    nps = {adaptive_horizon(cfg, vx=60 / 3.6, curvature=0.0, tau_s=t, ts=0.02)[0]
           for t in (0.0, 0.02, 0.04, 0.06)}  # fmt: skip
    assert len(nps) == 4


def _run(kind: str, kmh: float, ts: float, tmp: Path) -> tuple[float, set[int]]:
    scn = scenario_from_text(
        BASE, source="s", overrides={"speed_kmh": kmh, "ts_s": ts, "controller.kind": kind}
    )
    out = tmp / f"{kind}-{kmh}-{ts}"
    m = simulate(scn, out_dir=out, include_timing=False).metrics
    with (out / "trace.csv").open(encoding="utf-8") as f:
        nps = {int(float(r["np"])) for r in csv.DictReader(f)}
    err = m["tracking_error_m"]
    assert isinstance(err, dict)
    return float(err["mean"]), nps


@pytest.mark.slow
@pytest.mark.parametrize("ts", [0.01, 0.02, 0.05])
@pytest.mark.parametrize("kmh", [40.0, 80.0, 120.0])
def test_ampc_adapts_under_gaussian_delay(tmp_path: Path, kmh: float, ts: float) -> None:
    mpc, mpc_np = _run("mpc", kmh, ts, tmp_path)
    ampc, ampc_np = _run("ampc", kmh, ts, tmp_path)
    um, um_np = _run("um-ampc", kmh, ts, tmp_path)
    assert len(mpc_np) == 1
    assert len(ampc_np) >= 3, ampc_np  # several values over the run
    assert um_np == ampc_np  # the same rule, the same delay estimate
    assert ampc != mpc  # and it changes the tracking
    assert um != mpc
