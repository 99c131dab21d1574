"""Steer-by-wire front actuator: a position-controlled second-order steering system.

Mechanics at the pinion (angle theta, rad; front-wheel angle delta = theta / N, N the steering
ratio):

    J theta'' = T_m - B theta' + T_ext,    T_ext = -Fyf t r_w / a

with J the steering inertia (kg m^2), B the column damping (N m s/rad), T_ext the self-aligning
load: the front axle force Fyf (N) acting through the trail t (m) gives a kingpin moment,
carried to the rack by the steering arm a (m) and to the pinion by its radius r_w (m).

Motor torque, a PID with set-point weight b on P, derivative on the measured rate, clamped to
+-T_max with conditional-integration anti-windup:

    T_m = sat(kp (b ref - theta) + ki integral(ref - theta) - kd theta')

Gains by pole placement, J s^3 + (B + kd) s^2 + kp s + ki = J (s^2 + 2 zeta wn s + wn^2)(s + p):
kd = J (2 zeta wn + p) - B, kp = J (wn^2 + 2 zeta wn p), ki = J wn^2 p; b = ki / (kp p) puts the
reference zero on the pole -p, so the reference response is the pure second order (wn, zeta)
while the integrator rejects the aligning load.  Defaults wn = 2 pi 12 rad/s, zeta = 0.707,
p = wn: -3 dB bandwidth 12 Hz, 4.3 % overshoot, 10-90 % rise time 28 ms (small steps).

The reference ``ref`` is the latched target, clamped to +-``max_wheel_angle`` and converted to
a pinion angle, then rate limited to ``max_handwheel_rate``: it moves as a ramp, which is
integrated exactly within a step.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from hilbench.errors import ConfigError
from hilbench.vehicle.params import VehicleParams

__all__ = ["SbwGains", "SteerByWire", "ramp"]


@dataclass(frozen=True, slots=True)
class SbwGains:
    """Position-loop gains at the pinion: kp N m/rad, ki N m/(rad s), kd N m s/rad, b (-)."""

    kp: float
    ki: float
    kd: float
    b: float

    @classmethod
    def design(cls, params: VehicleParams) -> SbwGains:
        """Pole placement (see the module docstring).  kd < 0 means the motor cancels damping."""
        j, wn, zeta = params.steer_inertia, params.sbw_wn, params.sbw_zeta
        p = params.sbw_pole_ratio * wn
        kd = j * (2.0 * zeta * wn + p) - params.steer_damping
        kp = j * (wn * wn + 2.0 * zeta * wn * p)
        ki = j * wn * wn * p
        return cls(kp=kp, ki=ki, kd=kd, b=ki / (kp * p))


def ramp(ref0: float, target: float, max_step: float) -> float:
    """Rate limiter: ``ref0`` moved toward ``target`` by at most ``max_step`` (rad)."""
    step = target - ref0
    if step > max_step:
        return ref0 + max_step
    if step < -max_step:
        return ref0 - max_step
    return target


ActuatorRhs = Callable[[float, float, float, float, float], tuple[float, float, float, float]]


def _make_actuator_rhs(params: VehicleParams, gains: SbwGains) -> ActuatorRhs:
    """(theta, omega, integral, ref, load N m) -> (theta', omega', integral', T_m), the
    constants bound once (the plant's RK4 loop calls it four times per 1 ms step)."""
    kp, ki, kd, b = gains.kp, gains.ki, gains.kd, gains.b
    tmax, j, damping = params.motor_torque_max, params.steer_inertia, params.steer_damping

    def rhs(
        theta: float, omega: float, integral: float, ref: float, load_torque: float
    ) -> tuple[float, float, float, float]:
        err = ref - theta
        torque = kp * (b * ref - theta) + ki * integral - kd * omega
        d_int = err
        if torque > tmax:
            torque = tmax
            if err > 0.0:
                d_int = 0.0
        elif torque < -tmax:
            torque = -tmax
            if err < 0.0:
                d_int = 0.0
        return omega, (torque - damping * omega + load_torque) / j, d_int, torque

    return rhs


class SteerByWire:
    """The SBW actuator; its state is the pinion angle/rate, the PID integral and the reference.

    All angles at the pinion in rad (``delta`` = pinion angle / steering ratio).  The plant
    integrates these states together with the vehicle (the aligning load couples them) through
    :meth:`derivatives`; :meth:`advance` integrates the actuator alone (tests, bench checks).
    """

    def __init__(self, params: VehicleParams) -> None:
        self.params = params
        self.gains = SbwGains.design(params)
        self.ratio = params.steering_ratio
        self.rate_max = params.max_handwheel_rate
        self.ref_max = params.max_wheel_angle * params.steering_ratio
        self.torque_max = params.motor_torque_max
        self.load_per_newton = (
            -params.aligning_trail * params.pinion_radius / params.effective_steering_arm
        )
        self.rhs: ActuatorRhs = _make_actuator_rhs(params, self.gains)
        """:meth:`derivatives` as a closure over the constants (the plant's inner loop)."""
        self.theta = 0.0
        self.omega = 0.0
        self.integral = 0.0
        self.ref = 0.0

    def reset(self, delta: float = 0.0) -> None:
        """At rest at front-wheel angle ``delta`` (rad), reference equal to it, no integral."""
        self.theta = self.clamp_target(delta) * self.ratio
        self.omega = 0.0
        g = self.gains
        self.integral = g.kp * (1.0 - g.b) * self.theta / g.ki  # torque balance at rest
        self.ref = self.theta

    def clamp_target(self, target_delta: float) -> float:
        """Front-wheel target clamped to +-max_wheel_angle, rad (ConfigError if not finite)."""
        if not math.isfinite(target_delta):
            raise ConfigError(f"SteerByWire: target front-wheel angle not finite: {target_delta}")
        limit = self.params.max_wheel_angle
        return min(max(target_delta, -limit), limit)

    def derivatives(
        self, theta: float, omega: float, integral: float, ref: float, load_torque: float
    ) -> tuple[float, float, float, float]:
        """(theta', omega', integral', T_m) for pinion reference ``ref`` and load N m."""
        return self.rhs(theta, omega, integral, ref, load_torque)

    def aligning_torque(self, fyf: float) -> float:
        """Self-aligning load at the pinion for a front axle force ``fyf`` (N), N m."""
        return self.load_per_newton * fyf

    @property
    def delta(self) -> float:
        """Front-wheel angle, rad."""
        return self.theta / self.ratio

    @property
    def delta_rate(self) -> float:
        """Front-wheel angle rate, rad/s."""
        return self.omega / self.ratio

    @property
    def reference_delta(self) -> float:
        """Rate-limited reference as a front-wheel angle, rad."""
        return self.ref / self.ratio

    def advance(
        self, target_delta: float, duration: float, *, dt: float = 1e-3, load_torque: float = 0.0
    ) -> None:
        """Integrate the actuator alone for ``duration`` s (RK4 at ``dt``), target held.

        ``load_torque`` is a constant external torque at the pinion, N m.
        """
        if not (dt > 0.0 and duration >= 0.0):
            raise ConfigError(f"SteerByWire.advance: need dt > 0, duration >= 0 ({dt}, {duration})")
        steps = round(duration / dt)
        if abs(steps * dt - duration) > 1e-9:
            raise ConfigError(f"SteerByWire.advance: duration {duration} is not a multiple of {dt}")
        target = self.clamp_target(target_delta) * self.ratio
        th, om, iq, ref = self.theta, self.omega, self.integral, self.ref
        half = 0.5 * dt
        f = self.derivatives
        for _ in range(steps):
            ref_mid = ramp(ref, target, self.rate_max * half)
            ref_end = ramp(ref, target, self.rate_max * dt)
            k1 = f(th, om, iq, ref, load_torque)
            k2 = f(th + half * k1[0], om + half * k1[1], iq + half * k1[2], ref_mid, load_torque)
            k3 = f(th + half * k2[0], om + half * k2[1], iq + half * k2[2], ref_mid, load_torque)
            k4 = f(th + dt * k3[0], om + dt * k3[1], iq + dt * k3[2], ref_end, load_torque)
            th += dt / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
            om += dt / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
            iq += dt / 6.0 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])
            ref = ref_end
        self.theta, self.omega, self.integral, self.ref = th, om, iq, ref
