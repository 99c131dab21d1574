"""Our plant against CommonRoad's single-track model (commonroad-vehicle-models 3.0.2).

``vehicle_dynamics_st`` (states x, y, delta, v, psi, r, beta; inputs steering velocity and
longitudinal acceleration) has linear axle forces Fy_i = mu C_S Fz_i alpha_i with
Fz_f = m (g lr - a h) / L, Fz_r = m (g lf + a h) / L and, in 3.0.2, ONE normalised stiffness
C_S = -p_ky1 / p_dy1 for both axles (mu = p_dy1).  Two mappings:

* ``plain``: a car whose cornering stiffness per unit load is equal front and rear
  (cr = cf lf / lr, neutral steer): C_S = 2 cf / (mu Fz_f0), a = 0, CommonRoad used as is.
* ``effective``: our default car.  A constant acceleration input a shifts CommonRoad's axle
  loads so that mu C_S Fz_f = 2 cf and mu C_S Fz_r = 2 cr: C_S = 2 (cf + cr) / (mu m g),
  a h = g (lr - L cf / (cf + cr)) (h = 1 m); its speed derivative is zeroed (speed held, as our
  speed loop does).  The loads enter the model only through these stiffnesses.

Both models get the same delta(t) (ours through ``ideal_steering``, midpoint of each 1 ms
step; CommonRoad through its steering-angle state and the exact steering velocity).
Tolerances, as fractions of the CommonRoad peak over 4 s at 80 km/h: linear tyres without load
transfer 0.5 % (same equations up to atan vs small angles and cos(delta); measured <= 0.1 %);
Magic Formula tyres with load transfer 5 % (measured <= 1.8 %: at 1 deg the car runs at
0.29 g, where MF and load transfer take 2-4 % off the axle stiffness).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from vehiclemodels.vehicle_dynamics_st import vehicle_dynamics_st
from vehiclemodels.vehicle_parameters import setup_vehicle_parameters

from hilbench.vehicle import GRAVITY, TyreModel, VehicleParams, VehiclePlant

VX = 80.0 / 3.6
T_END = 4.0
AMP = math.radians(1.0)
OMEGA = 2.0 * math.pi * 0.5
Signal = Callable[[float], float]

INPUTS: dict[str, tuple[Signal, Signal]] = {
    "step": (lambda t: AMP, lambda t: 0.0),
    "sine": (lambda t: AMP * math.sin(OMEGA * t), lambda t: AMP * OMEGA * math.cos(OMEGA * t)),
}


def _commonroad_params(p: VehicleParams, mapping: str) -> tuple[Any, float]:
    q = setup_vehicle_parameters(vehicle_id=2)
    q.m, q.I_z, q.a, q.b, q.h_cg = p.mass, p.iz, p.lf, p.lr, p.cg_height
    cf, cr = 2.0 * p.cf, 2.0 * p.cr
    if mapping == "effective":
        c_s = (cf + cr) / (p.mu * p.mass * GRAVITY)
        q.h_s = 1.0
        accel = GRAVITY * (p.lr - p.wheelbase * cf / (cf + cr))
    else:
        c_s = cf / (p.mu * p.fz_front_axle)
        if not math.isclose(c_s * p.mu * p.fz_rear_axle, cr, rel_tol=1e-9):
            raise ValueError("plain mapping needs equal stiffness per unit load")
        q.h_s = p.cg_height
        accel = 0.0
    q.tire.p_dy1 = p.mu
    q.tire.p_ky1 = -c_s * p.mu
    q.longitudinal.a_max = q.longitudinal.v_switch = q.longitudinal.v_max = 100.0
    return q, accel


def _commonroad(p: VehicleParams, mapping: str, inp: str, times: np.ndarray) -> np.ndarray:
    q, accel = _commonroad_params(p, mapping)
    delta, delta_rate = INPUTS[inp]

    def rhs(t: float, x: np.ndarray) -> list[float]:
        f: list[float] = vehicle_dynamics_st(x, [delta_rate(t), accel], q)
        f[3] = 0.0
        return f

    x0 = [0.0, 0.0, delta(0.0), VX, 0.0, 0.0, 0.0]
    sol = solve_ivp(rhs, (0.0, T_END), x0, t_eval=times, rtol=1e-9, atol=1e-11, max_step=0.01)
    assert sol.success
    return np.vstack([sol.y[1], sol.y[5]])  # y, yaw rate


def _ours(p: VehicleParams, tyre: TyreModel, lt: bool, inp: str) -> np.ndarray:
    delta = INPUTS[inp][0]
    plant = VehiclePlant(p, vx_target=VX, tyre=tyre, load_transfer=lt, ideal_steering=True)
    out = [(0.0, 0.0)]
    for k in range(round(T_END / 1e-3)):
        s = plant.advance(delta((k + 0.5) * 1e-3), 1e-3)
        if (k + 1) % 10 == 0:
            out.append((s.y, s.r))
    return np.array(out).T


def _params(mapping: str) -> VehicleParams:
    p = VehicleParams()
    return p if mapping == "effective" else dataclasses.replace(p, cr=p.cf * p.lf / p.lr)


@pytest.mark.parametrize("inp", ["step", "sine"])
@pytest.mark.parametrize("mapping", ["effective", "plain"])
@pytest.mark.parametrize(
    ("tyre", "lt", "tol"), [("linear", False, 0.005), ("magic-formula", True, 0.05)]
)
def test_matches_commonroad_single_track(
    inp: str, mapping: str, tyre: TyreModel, lt: bool, tol: float
) -> None:
    p = _params(mapping)
    times = np.linspace(0.0, T_END, round(T_END / 0.01) + 1)
    ref = _commonroad(p, mapping, inp, times)
    ours = _ours(p, tyre, lt, inp)
    assert ours.shape == ref.shape
    for row in (0, 1):  # lateral position, yaw rate
        peak = np.abs(ref[row]).max()
        assert peak > 0.0
        assert np.abs(ours[row] - ref[row]).max() < tol * peak
