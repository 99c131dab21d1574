"""VehiclePlant: steady state vs the linear 2-DOF formulas, step-size convergence, API."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hilbench.errors import ConfigError
from hilbench.vehicle import VehicleParams, VehiclePlant, VehicleState

DELTA = math.radians(0.5)


@pytest.mark.parametrize("vx", [20.0, 30.0, 40.0])
def test_steady_yaw_rate_and_sideslip_full_model(vx: float) -> None:
    """MF tyres, load transfer, SBW actuator, 0.5 deg: yaw rate within 5 % of the 2-DOF value
    (measured 0.2 / 1.3 / 4.3 %: ay reaches 0.39 g at 40 m/s); sideslip within 0.03 deg
    (measured 0.002 / 0.012 / 0.025 deg; |beta| <= 0.48 deg, which crosses zero near 21 m/s,
    so a relative tolerance would be meaningless there)."""
    p = VehicleParams()
    plant = VehiclePlant(p, vx_target=vx)
    s = plant.advance(DELTA, 8.0)
    assert s.delta == pytest.approx(DELTA, rel=1e-4)
    assert s.vx == pytest.approx(vx, abs=1e-3)
    assert s.r == pytest.approx(p.steady_yaw_rate(s.vx, DELTA), rel=0.05)
    assert abs(s.beta - p.steady_sideslip(s.vx, DELTA)) < math.radians(0.03)
    assert s.ay == pytest.approx(s.vx * s.r, rel=1e-3)  # steady: vy' = 0


@pytest.mark.parametrize("vx", [20.0, 40.0])
def test_linear_tyres_reproduce_2dof_exactly(vx: float) -> None:
    """Linear tyres, no load transfer: only atan / cos(delta) separate it from the 2-DOF model."""
    p = VehicleParams()
    plant = VehiclePlant(p, vx_target=vx, tyre="linear", load_transfer=False)
    s = plant.advance(DELTA, 8.0)
    assert s.r == pytest.approx(p.steady_yaw_rate(s.vx, DELTA), rel=2e-4)
    assert s.beta == pytest.approx(p.steady_sideslip(s.vx, DELTA), abs=1e-6)


def _sine_run(dt: float) -> np.ndarray:
    plant = VehiclePlant(VehicleParams(), dt=dt, vx_target=80.0 / 3.6)
    ys = []
    for k in range(500):  # 2 deg, 0.5 Hz, target updated every 10 ms, for 5 s
        target = math.radians(2.0) * math.sin(2.0 * math.pi * 0.5 * 0.01 * k)
        ys.append(plant.advance(target, 0.01).y)
    return np.array(ys)


def test_halving_the_step_moves_the_path_less_than_1mm() -> None:
    coarse, fine = _sine_run(1e-3), _sine_run(5e-4)
    assert np.abs(coarse).max() > 5.0
    assert np.abs(coarse - fine).max() < 1e-3


def test_straight_and_deterministic() -> None:
    p = VehicleParams()
    plant = VehiclePlant(p, vx_target=25.0)
    plant.reset(x=10.0, y=2.0, psi=0.1, t=3.0)
    s = plant.advance(0.0, 1.0)
    assert s.t == pytest.approx(4.0)
    assert s.x == pytest.approx(10.0 + 25.0 * math.cos(0.1), abs=1e-9)
    assert s.y == pytest.approx(2.0 + 25.0 * math.sin(0.1), abs=1e-9)
    assert (s.vy, s.r, s.delta) == (0.0, 0.0, 0.0)

    def run() -> VehicleState:
        q = VehiclePlant(p, vx_target=25.0)
        for k in range(100):
            q.advance(0.02 * math.sin(0.1 * k), 0.02)
        return q.state

    assert run() == run()


def test_speed_loop_holds_vx_in_a_manoeuvre() -> None:
    plant = VehiclePlant(VehicleParams(), vx_target=30.0)
    vxs = [plant.advance(math.radians(3.0) * math.sin(0.2 * k), 0.02).vx for k in range(150)]
    assert min(vxs) > 29.8
    assert max(vxs) < 30.2


def test_state_outputs_are_consistent() -> None:
    p = VehicleParams()
    plant = VehiclePlant(p, vx_target=25.0)
    s = plant.advance(math.radians(1.0), 2.0)
    assert s.alpha_f == pytest.approx(s.delta - math.atan((s.vy + p.lf * s.r) / s.vx))
    assert s.alpha_r == pytest.approx(-math.atan((s.vy - p.lr * s.r) / s.vx))
    assert s.ay == pytest.approx((s.fyf * math.cos(s.delta) + s.fyr) / p.mass)
    assert p.lf * s.fyf * math.cos(s.delta) == pytest.approx(p.lr * s.fyr, rel=1e-3)


def test_angle_limit_and_ideal_steering() -> None:
    plant = VehiclePlant(VehicleParams(), vx_target=10.0)
    assert plant.advance(math.radians(30.0), 1.0).delta == pytest.approx(math.radians(10.0), 1e-5)
    ideal = VehiclePlant(VehicleParams(), vx_target=10.0, ideal_steering=True)
    s = ideal.advance(math.radians(1.0), 0.001)
    assert s.delta == pytest.approx(math.radians(1.0))
    assert s.delta_rate == 0.0


def test_large_steer_stays_bounded() -> None:
    """10 deg sine at 120 km/h: far beyond the tyres; ay saturates below mu g, no blow-up."""
    p = VehicleParams()
    plant = VehiclePlant(p, vx_target=120.0 / 3.6)
    ays = []
    for k in range(300):
        s = plant.advance(math.radians(10.0) * math.sin(math.pi * 0.02 * k), 0.02)
        ays.append(abs(s.ay))
    assert all(math.isfinite(v) for v in (s.x, s.y, s.vx, s.vy, s.r))
    assert max(ays) < p.mu * 9.81
    assert max(ays) > 0.8 * p.mu * 9.81


@pytest.mark.parametrize("duration", [0.0015, -0.001, math.inf])
def test_bad_duration_raises(duration: float) -> None:
    plant = VehiclePlant(VehicleParams(), vx_target=10.0)
    with pytest.raises(ConfigError):
        plant.advance(0.0, duration)


def test_bad_construction_raises() -> None:
    with pytest.raises(ConfigError):
        VehiclePlant(VehicleParams(), vx_target=0.0)
    with pytest.raises(ConfigError):
        VehiclePlant(VehicleParams(), vx_target=10.0, dt=0.1)
    plant = VehiclePlant(VehicleParams(), vx_target=10.0)
    with pytest.raises(ConfigError):
        plant.advance(math.nan, 0.001)
    assert plant.advance(0.0, 0.0).t == 0.0


@pytest.mark.parametrize(
    ("tyre", "load_transfer", "vx"),
    [("magic-formula", True, 33.3), ("linear", False, 20.0), ("magic-formula", False, 3.0)],
)
def test_fused_stepper_equals_the_readable_rk4_bit_for_bit(
    tyre: str, load_transfer: bool, vx: float
) -> None:
    """The inlined RK4 (the plant's hot loop) and ``_rhs`` through the reference loop take the
    same steps to the last bit: a slalom with full-lock steps (motor torque and rate limit
    saturate, the inner tyre unloads) and a speed target far off (the drive force clamps)."""
    p = VehicleParams()
    fast = VehiclePlant(p, vx_target=vx, tyre=tyre, load_transfer=load_transfer)  # type: ignore[arg-type]
    slow = VehiclePlant(p, vx_target=vx, tyre=tyre, load_transfer=load_transfer)  # type: ignore[arg-type]
    slow._stepper = None  # the reference RK4
    fast._vx = slow._vx = 0.5 * vx  # the speed loop starts saturated
    targets = [0.0, 0.6, -0.6, 0.02, -0.3, 0.6, 0.0, -0.01] * 6
    saturated = False
    for target in targets:
        a = fast.advance(target, 0.1)
        b = slow.advance(target, 0.1)
        assert a == b
        saturated |= abs(a.delta_rate) * p.steering_ratio >= 0.99 * p.max_handwheel_rate
    assert saturated
    assert fast._stepper is not None
