"""Nonlinear single-track vehicle with load transfer, SBW actuator and speed loop (RK4).

Ground frame x forward, y left, psi yaw (rad, 0 along +x); body velocities vx, vy at the CG
(m/s), yaw rate r (rad/s); front-wheel angle delta (rad) from the SBW actuator.

    alpha_f = delta - atan((vy + lf r) / vx),   alpha_r = -atan((vy - lr r) / vx)
    m (vx' - vy r) = Fx - Fyf sin(delta)
    m (vy' + vx r) = Fyf cos(delta) + Fyr
    Iz r'          = lf Fyf cos(delta) - lr Fyr
    x' = vx cos(psi) - vy sin(psi),   y' = vx sin(psi) + vy cos(psi),   psi' = r

Fyf, Fyr are axle forces, each the sum of an inner and an outer tyre
(:mod:`hilbench.vehicle.tyre`) with loads Fz0 -+ s_i dFz: the lateral load transfer
dFz -> m ay h / w (ay = (Fyf cos(delta) + Fyr) / m) through a first-order roll lag, split by the
front share s_f (rear 1 - s_f); an unloaded inner tyre stays at Fz = 0.  Fx is the rear drive
force of a PI speed loop (critically damped at ``speed_wn``, clamped to +-mu Fz_rear, with
anti-windup); combined slip and longitudinal load transfer are ignored.  vx in the slip angles
is floored at ``v_slip_min``.  See docs/plant.md.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Literal

import numpy as np

from hilbench import kernels
from hilbench.errors import ConfigError
from hilbench.vehicle import plant_kernel
from hilbench.vehicle.params import VehicleParams
from hilbench.vehicle.state import VehicleState
from hilbench.vehicle.steering import SteerByWire, ramp
from hilbench.vehicle.stepping import FixedStep, whole_steps
from hilbench.vehicle.tyre import StiffnessLaw

__all__ = ["TyreModel", "VehiclePlant"]

TyreModel = Literal["magic-formula", "linear"]

_Forces = tuple[float, float, float, float]
_ForceFn = Callable[[float, float, float, float, float], _Forces]


_AxleFn = Callable[[float, float, float, float], float]


def _make_axle(params: VehicleParams, tyre: TyreModel) -> tuple[_AxleFn, float, float]:
    """Closure (alpha, Fz0, dFz, K per N of load) -> axle force, N (the inner and the outer
    tyre at Fz0 -+ dFz); with the linear slopes (front, rear) it takes."""
    law = StiffnessLaw.fit(params)
    pacejka = law.kind == "pacejka89"
    c1, c2 = law.c1, law.c2
    mu, cc, ee = params.mu, params.mf_c, params.mf_e
    magic = tyre == "magic-formula"
    atan, sin = math.atan, math.sin

    def axle(alpha: float, fz0: float, dfz: float, k_lin: float) -> float:
        if dfz > fz0:
            dfz = fz0
        elif dfz < -fz0:
            dfz = -fz0
        total = 0.0
        for fz in (fz0 + dfz, fz0 - dfz):
            if fz <= 0.0:
                continue
            if pacejka:
                u = fz / c2
                k = 2.0 * c1 * u / (1.0 + u * u)
            else:
                k = k_lin * fz
            if magic:
                x = k / (cc * mu * fz) * alpha
                total += mu * fz * sin(cc * atan(x - ee * (x - atan(x))))
            else:
                total += k * alpha
        return total

    return axle, c1, c2


def _make_forces(params: VehicleParams, tyre: TyreModel, load_transfer: bool) -> _ForceFn:
    """Closure (vx, vy, r, delta, dfz) -> (alpha_f, alpha_r, Fyf, Fyr), axle forces in N."""
    axle, c1, c2 = _make_axle(params, tyre)
    lf, lr, vmin = params.lf, params.lr, params.v_slip_min
    fzf0, fzr0 = 0.5 * params.fz_front_axle, 0.5 * params.fz_rear_axle
    share_f = params.front_load_transfer_share if load_transfer else 0.0
    share_r = (1.0 - params.front_load_transfer_share) if load_transfer else 0.0
    atan = math.atan

    def forces(vx: float, vy: float, r: float, delta: float, dfz: float) -> _Forces:
        v = vx if vx > vmin else vmin
        alpha_f = delta - atan((vy + lf * r) / v)
        alpha_r = -atan((vy - lr * r) / v)
        fyf = axle(alpha_f, fzf0, share_f * dfz, c1)
        fyr = axle(alpha_r, fzr0, share_r * dfz, c2)
        return alpha_f, alpha_r, fyf, fyr

    return forces


_Stepper = Callable[[list[float], float, float, int], tuple[list[float], float]]


def _make_stepper(plant: VehiclePlant, tyre: TyreModel, load_transfer: bool) -> _Stepper:
    """The RK4 loop of :meth:`VehiclePlant._integrate` with the vehicle's right-hand side
    inlined.

    The same floating-point operations in the same order as ``_integrate_reference`` (the
    readable form: ``_rhs`` -> ``forces``, ``SteerByWire.derivatives``), sharing their tyre
    (``_make_axle``) and actuator (``SteerByWire.rhs``) closures, so the results are bit for
    bit the same (tests/vehicle/test_vehicle_plant.py checks it); what is saved is the
    attribute lookups, the ``forces`` call and the per-stage lists, four evaluations per 1 ms
    step: the plant was a third of a lockstep bench run's CPU.  Real steering only (the
    ideal-steering check model keeps the reference form).
    """
    params, sbw = plant.params, plant.sbw
    axle, c1, c2 = _make_axle(params, tyre)
    lf, lr, vmin = params.lf, params.lr, params.v_slip_min
    fzf0, fzr0 = 0.5 * params.fz_front_axle, 0.5 * params.fz_rear_axle
    share_f = params.front_load_transfer_share if load_transfer else 0.0
    share_r = (1.0 - params.front_load_transfer_share) if load_transfer else 0.0
    m, iz, roll_lag = params.mass, params.iz, params.roll_lag
    vx_target, kp_v, ki_v, fx_max = plant.vx_target, plant._kp_v, plant._ki_v, plant._fx_max
    lt_gain = plant._lt_gain
    ratio, actuator, load_per_newton = sbw.ratio, sbw.rhs, sbw.load_per_newton
    rate_max = sbw.rate_max
    atan, sin, cos = math.atan, math.sin, math.cos

    def rhs(
        psi: float,
        vx: float,
        vy: float,
        r: float,
        th: float,
        om: float,
        iq: float,
        ei: float,
        dfz: float,
        ref: float,
    ) -> tuple[float, ...]:
        delta = th / ratio
        v = vx if vx > vmin else vmin
        fyf = axle(delta - atan((vy + lf * r) / v), fzf0, share_f * dfz, c1)
        fyr = axle(-atan((vy - lr * r) / v), fzr0, share_r * dfz, c2)
        cd, sd = cos(delta), sin(delta)
        err_v = vx_target - vx
        fx = kp_v * err_v + ki_v * ei
        d_ei = err_v
        if fx > fx_max:
            fx = fx_max
            d_ei = 0.0 if err_v > 0.0 else err_v
        elif fx < -fx_max:
            fx = -fx_max
            d_ei = 0.0 if err_v < 0.0 else err_v
        fy_body = fyf * cd + fyr
        d_th, d_om, d_iq, _ = actuator(th, om, iq, ref, load_per_newton * fyf)
        cp, sp = cos(psi), sin(psi)
        return (
            vx * cp - vy * sp,
            vx * sp + vy * cp,
            r,
            (fx - fyf * sd) / m + vy * r,
            fy_body / m - vx * r,
            (lf * fyf * cd - lr * fyr) / iz,
            d_th,
            d_om,
            d_iq,
            d_ei,
            (lt_gain * fy_body / m - dfz) / roll_lag,
        )

    def integrate(
        s: list[float], ref: float, target: float, steps: int
    ) -> tuple[list[float], float]:
        dt = plant.dt
        half = 0.5 * dt
        sixth = dt / 6.0
        rate_half, rate_full = rate_max * half, rate_max * dt
        x, y, psi, vx, vy, r, th, om, iq, ei, dfz = s
        for _ in range(steps):
            step = target - ref
            ref_mid = (
                ref + rate_half
                if step > rate_half
                else ref - rate_half
                if step < -rate_half
                else target
            )
            ref_end = (
                ref + rate_full
                if step > rate_full
                else ref - rate_full
                if step < -rate_full
                else target
            )
            a1, a2, a3, a4, a5, a6, a7, a8, a9, a10, a11 = rhs(
                psi, vx, vy, r, th, om, iq, ei, dfz, ref
            )
            b1, b2, b3, b4, b5, b6, b7, b8, b9, b10, b11 = rhs(
                psi + half * a3,
                vx + half * a4,
                vy + half * a5,
                r + half * a6,
                th + half * a7,
                om + half * a8,
                iq + half * a9,
                ei + half * a10,
                dfz + half * a11,
                ref_mid,
            )
            c1_, c2_, c3, c4, c5, c6, c7, c8, c9, c10, c11 = rhs(
                psi + half * b3,
                vx + half * b4,
                vy + half * b5,
                r + half * b6,
                th + half * b7,
                om + half * b8,
                iq + half * b9,
                ei + half * b10,
                dfz + half * b11,
                ref_mid,
            )
            d1, d2, d3, d4, d5, d6, d7, d8, d9, d10, d11 = rhs(
                psi + dt * c3,
                vx + dt * c4,
                vy + dt * c5,
                r + dt * c6,
                th + dt * c7,
                om + dt * c8,
                iq + dt * c9,
                ei + dt * c10,
                dfz + dt * c11,
                ref_end,
            )
            x = x + sixth * (a1 + 2.0 * (b1 + c1_) + d1)
            y = y + sixth * (a2 + 2.0 * (b2 + c2_) + d2)
            psi = psi + sixth * (a3 + 2.0 * (b3 + c3) + d3)
            vx = vx + sixth * (a4 + 2.0 * (b4 + c4) + d4)
            vy = vy + sixth * (a5 + 2.0 * (b5 + c5) + d5)
            r = r + sixth * (a6 + 2.0 * (b6 + c6) + d6)
            th = th + sixth * (a7 + 2.0 * (b7 + c7) + d7)
            om = om + sixth * (a8 + 2.0 * (b8 + c8) + d8)
            iq = iq + sixth * (a9 + 2.0 * (b9 + c9) + d9)
            ei = ei + sixth * (a10 + 2.0 * (b10 + c10) + d10)
            dfz = dfz + sixth * (a11 + 2.0 * (b11 + c11) + d11)
            ref = ref_end
        return [x, y, psi, vx, vy, r, th, om, iq, ei, dfz], ref

    return integrate


class VehiclePlant(FixedStep):
    """The vehicle plant: ``advance(target_delta, duration)`` holds the target, integrates RK4.

    ``tyre`` ("magic-formula" default, or "linear": Fy = K(Fz) alpha per tyre) and
    ``load_transfer`` select the tyre forces; ``ideal_steering=True`` bypasses the actuator
    (delta = the clamped target, delta_rate 0) so the vehicle model can be checked alone.
    Deterministic; time is t0 + (steps taken) * dt, no accumulated rounding.
    """

    def __init__(
        self,
        params: VehicleParams,
        *,
        dt: float = 1e-3,
        vx_target: float,
        tyre: TyreModel = "magic-formula",
        load_transfer: bool = True,
        ideal_steering: bool = False,
    ) -> None:
        if not (math.isfinite(dt) and 0.0 < dt <= 0.01):
            raise ConfigError(f"VehiclePlant: dt must be in (0, 0.01] s, got {dt}")
        if not (math.isfinite(vx_target) and vx_target > 0.0):
            raise ConfigError(f"VehiclePlant: vx_target must be > 0 m/s, got {vx_target}")
        if tyre not in ("magic-formula", "linear"):
            raise ConfigError(f"VehiclePlant: tyre must be 'magic-formula' or 'linear', got {tyre}")
        self.params = params
        self.dt = dt
        self.vx_target = vx_target
        self.ideal_steering = ideal_steering
        self.sbw = SteerByWire(params)
        self._forces = _make_forces(params, tyre, load_transfer)
        m = params.mass
        self._kp_v = 2.0 * m * params.speed_wn
        self._ki_v = m * params.speed_wn**2
        self._fx_max = params.mu * params.fz_rear_axle
        self._lt_gain = m * params.cg_height / params.track_width
        self._stepper = None if ideal_steering else _make_stepper(self, tyre, load_transfer)
        # the compiled twin of the stepper (hilbench.kernels: bit-identical states)
        self._kernel_c = (
            plant_kernel.constants(self, tyre, load_transfer)
            if kernels.enabled() and not ideal_steering
            else None
        )
        self._kernel_s = np.empty(11)
        self.reset(x=0.0)

    def reset(self, *, x: float, y: float = 0.0, psi: float = 0.0, t: float = 0.0) -> None:
        """Straight ahead at ``vx_target``, steering centred and at rest, at pose (x, y, psi)."""
        for name, value in (("x", x), ("y", y), ("psi", psi), ("t", t)):
            if not math.isfinite(value):
                raise ConfigError(f"VehiclePlant.reset: {name} must be finite, got {value}")
        self._t0 = t
        self._steps = 0
        self._x, self._y, self._psi = x, y, psi
        self._vx, self._vy, self._r = self.vx_target, 0.0, 0.0
        self._ei = 0.0
        self._dfz = 0.0
        self._delta_ideal = 0.0
        self.sbw.reset(0.0)
        self._state = self._make_state()

    def advance(self, target_delta: float, duration: float) -> VehicleState:
        """Integrate ``duration`` s (a multiple of dt within 1e-9) holding ``target_delta`` (rad).

        Returns the state at the end.  ConfigError for a bad duration or a non-finite target.
        """
        steps = whole_steps(duration, self.dt, "VehiclePlant")
        target = self.sbw.clamp_target(target_delta)
        if self.ideal_steering:
            self._delta_ideal = target
        self._integrate(target * self.sbw.ratio, steps)
        self._steps += steps
        self._state = self._make_state()
        return self._state

    def close(self) -> None:
        """Nothing to release (the :class:`~hilbench.plant.Plant` protocol)."""

    def _rhs(self, s: Sequence[float], ref: float) -> tuple[float, ...]:
        """Derivatives of s = (x, y, psi, vx, vy, r, theta, omega, int_steer, int_speed, dFz).

        ``ref`` is the pinion reference at the stage time, rad.
        """
        _, _, psi, vx, vy, r, th, om, iq, ei, dfz = s
        sbw = self.sbw
        delta = self._delta_ideal if self.ideal_steering else th / sbw.ratio
        _, _, fyf, fyr = self._forces(vx, vy, r, delta, dfz)
        m = self.params.mass
        cd, sd = math.cos(delta), math.sin(delta)
        err_v = self.vx_target - vx
        fx = self._kp_v * err_v + self._ki_v * ei
        d_ei = err_v
        if fx > self._fx_max:
            fx = self._fx_max
            d_ei = 0.0 if err_v > 0.0 else err_v
        elif fx < -self._fx_max:
            fx = -self._fx_max
            d_ei = 0.0 if err_v < 0.0 else err_v
        fy_body = fyf * cd + fyr
        d_vx = (fx - fyf * sd) / m + vy * r
        d_vy = fy_body / m - vx * r
        d_r = (self.params.lf * fyf * cd - self.params.lr * fyr) / self.params.iz
        d_dfz = (self._lt_gain * fy_body / m - dfz) / self.params.roll_lag
        if self.ideal_steering:
            d_th = d_om = d_iq = 0.0
        else:
            d_th, d_om, d_iq, _ = sbw.derivatives(th, om, iq, ref, sbw.aligning_torque(fyf))
        cp, sp = math.cos(psi), math.sin(psi)
        return (
            vx * cp - vy * sp,
            vx * sp + vy * cp,
            r,
            d_vx,
            d_vy,
            d_r,
            d_th,
            d_om,
            d_iq,
            d_ei,
            d_dfz,
        )

    def _integrate(self, target_pinion: float, steps: int) -> None:
        if self._stepper is None:
            self._integrate_reference(target_pinion, steps)
            return
        sbw = self.sbw
        s = [self._x, self._y, self._psi, self._vx, self._vy, self._r]
        s += [sbw.theta, sbw.omega, sbw.integral, self._ei, self._dfz]
        if self._kernel_c is not None:
            ks = self._kernel_s
            ks[:] = s
            ref = plant_kernel.rk4_steps(ks, sbw.ref, target_pinion, steps, self._kernel_c)
            sbw.ref = float(ref)
            s = ks.tolist()
        else:
            s, sbw.ref = self._stepper(s, sbw.ref, target_pinion, steps)
        self._x, self._y, self._psi, self._vx, self._vy, self._r = s[:6]
        sbw.theta, sbw.omega, sbw.integral = s[6], s[7], s[8]
        self._ei, self._dfz = s[9], s[10]

    def _integrate_reference(self, target_pinion: float, steps: int) -> None:
        """RK4 through :meth:`_rhs`: the readable form the fused stepper must equal."""
        sbw = self.sbw
        s = [
            self._x,
            self._y,
            self._psi,
            self._vx,
            self._vy,
            self._r,
            sbw.theta,
            sbw.omega,
            sbw.integral,
            self._ei,
            self._dfz,
        ]
        ref = sbw.ref
        dt = self.dt
        half = 0.5 * dt
        sixth = dt / 6.0
        rate_half, rate_full = sbw.rate_max * half, sbw.rate_max * dt
        f = self._rhs
        n = len(s)
        for _ in range(steps):
            ref_mid = ramp(ref, target_pinion, rate_half)
            ref_end = ramp(ref, target_pinion, rate_full)
            k1 = f(s, ref)
            s2 = [s[i] + half * k1[i] for i in range(n)]
            k2 = f(s2, ref_mid)
            s3 = [s[i] + half * k2[i] for i in range(n)]
            k3 = f(s3, ref_mid)
            s4 = [s[i] + dt * k3[i] for i in range(n)]
            k4 = f(s4, ref_end)
            s = [s[i] + sixth * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]) for i in range(n)]
            ref = ref_end
        self._x, self._y, self._psi, self._vx, self._vy, self._r = s[:6]
        sbw.theta, sbw.omega, sbw.integral = s[6], s[7], s[8]
        self._ei, self._dfz = s[9], s[10]
        sbw.ref = ref

    def _make_state(self) -> VehicleState:
        sbw = self.sbw
        if self.ideal_steering:
            delta, delta_rate = self._delta_ideal, 0.0
        else:
            delta, delta_rate = sbw.delta, sbw.delta_rate
        alpha_f, alpha_r, fyf, fyr = self._forces(self._vx, self._vy, self._r, delta, self._dfz)
        ay = (fyf * math.cos(delta) + fyr) / self.params.mass
        return VehicleState(
            t=self.t,
            x=self._x,
            y=self._y,
            psi=self._psi,
            vx=self._vx,
            vy=self._vy,
            r=self._r,
            delta=delta,
            delta_rate=delta_rate,
            ay=ay,
            alpha_f=alpha_f,
            alpha_r=alpha_r,
            fyf=fyf,
            fyr=fyr,
        )
