"""``plant.kind: commonroad-mb``: the CommonRoad multi-body model runs, tracks and is mapped."""

from __future__ import annotations

import sys

import pytest

from hilbench.errors import ConfigError
from hilbench.plant import Pose
from hilbench.plant.commonroad import CommonRoadMbPlant, mb_parameters
from hilbench.scenario import load_scenario
from hilbench.scenario.model import VehicleConfig
from hilbench.sim.runner import simulate
from hilbench.vehicle import VehicleParams, VehiclePlant
from tests.helpers import ROOT

pytest.importorskip("vehiclemodels")

V80 = 80.0 / 3.6


def test_vehicle_fields_of_the_same_meaning_are_mapped() -> None:
    from vehiclemodels.parameters_vehicle2 import parameters_vehicle2

    cfg = VehicleConfig(
        mass_kg=1600.0, iz_kgm2=2100.0, lf_m=1.2, lr_m=1.5, mu=0.6, track_width_m=1.6
    )
    params = VehicleParams.from_config(cfg)
    p, nominal = mb_parameters(params), parameters_vehicle2()
    assert p.m == 1600.0 and p.m_s + p.m_uf + p.m_ur == pytest.approx(1600.0)
    assert p.m_s / p.m == pytest.approx(nominal.m_s / nominal.m)  # the split is kept
    assert (p.I_z, p.a, p.b, p.T_f, p.T_r) == (2100.0, 1.2, 1.5, 1.6, 1.6)
    assert p.h_s == p.h_cg == params.cg_height
    assert p.tire.p_dy1 == pytest.approx(0.6)
    assert p.tire.p_dx1 / p.tire.p_dy1 == pytest.approx(nominal.tire.p_dx1 / nominal.tire.p_dy1)
    rate = params.max_handwheel_rate / params.steering_ratio
    assert (p.steering.v_min, p.steering.v_max) == (-rate, rate)
    # no counterpart: kept as CommonRoad's vehicle 2, and the nominal set is not modified
    assert p.K_zt == nominal.K_zt and p.tire.p_ky1 == nominal.tire.p_ky1
    assert parameters_vehicle2().tire.p_dy1 == nominal.tire.p_dy1


def test_straight_ahead_holds_speed_and_drifts_little() -> None:
    """Wheel held at 0 for 2 s at 80 km/h: the speed loop holds vx; the line drifts by
    millimetres (measured 7.5 mm: CommonRoad's tyre set has offsets at zero slip, p_hy1,
    p_vy1, and open loop a slow yaw oscillation grows, the same at 0.5, 1 and 2 ms steps)."""
    plant = CommonRoadMbPlant(VehicleParams(), dt=0.002, pose=Pose(x=-5.0, y=1.0, psi=0.0, vx=V80))
    for _ in range(100):
        s = plant.advance(0.0, 0.02)
    assert s.t == pytest.approx(2.0)
    assert s.x == pytest.approx(-5.0 + 2.0 * V80, abs=0.05)
    assert abs(s.y - 1.0) < 0.02 and abs(s.psi) < 0.005 and abs(s.vx - V80) < 1e-3


def test_steady_yaw_rate_is_of_the_single_track_order() -> None:
    """Same vehicle.*, a 0.01 rad step at 80 km/h: the two models' steady yaw rates agree
    within 30 % (measured: multi-body 0.0861, single-track 0.0723 rad/s, +19 %: the
    CommonRoad tyres are stiffer than cf, cr)."""
    params = VehicleParams()
    mb = CommonRoadMbPlant(params, dt=0.002, pose=Pose(0.0, 0.0, 0.0, V80))
    st = VehiclePlant(params, dt=0.002, vx_target=V80)
    st.reset(x=0.0)
    for _ in range(150):
        r_mb = mb.advance(0.01, 0.02).r
        r_st = st.advance(0.01, 0.02).r
    assert 0.7 < r_mb / r_st < 1.3
    assert mb.state.delta == pytest.approx(0.01, abs=1e-6)  # the servo reached the target


@pytest.mark.slow
def test_commonroad_plant_tracks_the_followable_dlc() -> None:
    scn = load_scenario(
        ROOT / "scenarios" / "followable-dlc-80.yaml",
        overrides={"plant.kind": "commonroad-mb", "plant.dt_s": 0.002, "delay.kind": "none"},
    )
    res = simulate(scn, include_timing=False)
    assert res.metrics["complete"] is True
    te = res.metrics["tracking_error_m"]
    assert isinstance(te, dict)
    # measured: mean 0.0076 m, peak 0.049 m (single-track plant: 0.0094, 0.070)
    assert te["mean"] < 0.03 and te["peak"] < 0.15


def test_missing_vehiclemodels_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "vehiclemodels.init_mb", None)
    with pytest.raises(ConfigError, match=r"pip install 'hilbench\[commonroad\]'"):
        CommonRoadMbPlant(VehicleParams(), dt=0.002, pose=Pose(0.0, 0.0, 0.0, V80))
