"""VehicleParams: defaults, config mapping, validation, the linear 2-DOF steady-state helpers."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from hilbench.errors import ConfigError
from hilbench.scenario.model import VehicleConfig
from hilbench.vehicle import VehicleParams


def test_defaults_and_derived() -> None:
    p = VehicleParams()
    assert p.wheelbase == pytest.approx(2.578)
    assert p.fz_front_axle + p.fz_rear_axle == pytest.approx(1416.0 * 9.81)
    assert p.fz_front_axle == pytest.approx(1416.0 * 9.81 * 1.562 / 2.578)
    assert p.steer_damping == pytest.approx(0.025 * 180.0 / math.pi)  # 1.432 N m s/rad
    assert p.effective_steering_arm == pytest.approx(0.9)
    assert p.front_load_transfer_share == pytest.approx(1.562 / 2.578)


def test_from_config_maps_every_field() -> None:
    cfg = VehicleConfig(
        mass_kg=1500.0,
        iz_kgm2=2000.0,
        lf_m=1.1,
        lr_m=1.5,
        cf_n_per_rad=90000.0,
        cr_n_per_rad=85000.0,
        mu=0.5,
        cg_height_m=0.6,
        track_width_m=1.6,
        steering_ratio=15.0,
    )
    p = VehicleParams.from_config(cfg)
    got = (p.mass, p.iz, p.lf, p.lr, p.cf, p.cr, p.mu, p.cg_height, p.track_width)
    assert got == (1500.0, 2000.0, 1.1, 1.5, 90000.0, 85000.0, 0.5, 0.6, 1.6)
    assert p.steering_ratio == 15.0
    assert VehicleParams.from_config(VehicleConfig()) == VehicleParams()


@pytest.mark.parametrize(
    "change", [{"mass": -1.0}, {"mu": 0.0}, {"mf_c": 2.5}, {"cg_height": math.nan}, {"mf_e": 1.0}]
)
def test_invalid_values_raise_config_error(change: dict[str, float]) -> None:
    with pytest.raises(ConfigError):
        dataclasses.replace(VehicleParams(), **change)


def test_understeer_sign() -> None:
    p = VehicleParams()
    assert p.lr * p.cr > p.lf * p.cf
    assert p.understeer_gradient == pytest.approx(3.7995e-4, rel=1e-3)
    # Understeer: yaw rate below the kinematic vx delta / L, more so at speed.
    assert p.steady_yaw_rate(30.0, 0.01) < 30.0 * 0.01 / p.wheelbase
    oversteer = dataclasses.replace(p, lf=1.562, lr=1.016)
    assert oversteer.understeer_gradient < 0.0


@pytest.mark.parametrize("vx", [5.0, 20.0, 30.0, 40.0])
def test_steady_formulas_solve_the_linear_2dof_model(vx: float) -> None:
    """Closed forms against the equilibrium of the linear 2-DOF model [vy, r] (Eq. 1 type)."""
    p = VehicleParams()
    cf, cr, m, iz, lf, lr = 2 * p.cf, 2 * p.cr, p.mass, p.iz, p.lf, p.lr
    a = np.array(
        [
            [-(cf + cr) / (m * vx), (lr * cr - lf * cf) / (m * vx) - vx],
            [(lr * cr - lf * cf) / (iz * vx), -(lf * lf * cf + lr * lr * cr) / (iz * vx)],
        ]
    )
    b = np.array([cf / m, lf * cf / iz])
    delta = 0.01
    vy, r = np.linalg.solve(a, -b * delta)
    assert p.steady_yaw_rate(vx, delta) == pytest.approx(r, rel=1e-12)
    assert p.steady_sideslip(vx, delta) == pytest.approx(vy / vx, rel=1e-12)
