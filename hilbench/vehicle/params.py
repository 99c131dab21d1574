"""Vehicle, tyre and steer-by-wire parameters of the plant (SI units throughout).

Sources (the tags of ``docs/plant.md``): **P** the paper, **CS** the CarSim "C-Class,
Hatchback" preset, **G** Gong et al.'s MPC code, **A** assumed here; every value, its tag and
its reasoning are in ``docs/plant.md`` ("Parameters").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hilbench.errors import ConfigError
from hilbench.scenario.model import VehicleConfig

__all__ = ["GRAVITY", "VehicleParams"]

GRAVITY = 9.81
"""Gravitational acceleration, m/s^2."""

_POSITIVE = (
    "mass",
    "iz",
    "lf",
    "lr",
    "cf",
    "cr",
    "mu",
    "track_width",
    "steering_ratio",
    "mf_b",
    "mf_c",
    "steer_inertia",
    "pinion_radius",
    "max_wheel_angle",
    "max_handwheel_rate",
    "motor_torque_max",
    "sbw_wn",
    "sbw_zeta",
    "sbw_pole_ratio",
    "speed_wn",
    "roll_lag",
    "v_slip_min",
)
_NON_NEGATIVE = ("cg_height", "mf_e", "steer_damping", "aligning_trail")


@dataclass(frozen=True, slots=True)
class VehicleParams:
    """Parameters of the single-track plant and its steer-by-wire actuator.

    Vehicle (CS unless noted): ``mass`` total mass, kg (1416); ``iz`` yaw inertia, kg m^2
    (1523, P); ``lf``/``lr`` CG to front/rear axle, m; ``cf``/``cr`` cornering stiffness **per
    tyre**, N/rad (the linear controller model of the paper's Eq. 1 uses 2 cf, 2 cr per axle);
    ``mu`` road friction (A, as G); ``cg_height`` m (A); ``track_width`` m (A);
    ``steering_ratio`` handwheel/pinion angle per front-wheel angle (A, as G).

    Tyre (CS): simplified Magic Formula shape factors ``mf_b``, ``mf_c``, ``mf_e``; the peak is
    D = mu Fz per tyre.  ``mf_b`` is the CS value; the plant's default tyre recomputes B per
    tyre from a load-dependent cornering stiffness fitted to cf/cr (see
    :class:`hilbench.vehicle.tyre.StiffnessLaw`); B at the front static load is 14.59, within
    0.3 % of ``mf_b``.

    Steering system (P): ``steer_inertia`` J, kg m^2, and ``steer_damping`` B, N m s/rad
    (the paper's 0.025 N m s/deg times 180/pi), both at the pinion; ``pinion_radius`` r_w, m.
    Actuator (A): ``max_wheel_angle`` target clamp, rad (10 deg, G); ``max_handwheel_rate``
    reference rate limit at the pinion, rad/s (500 deg/s); ``motor_torque_max`` N m at the
    pinion; position loop designed by pole placement (``sbw_wn`` rad/s, ``sbw_zeta``,
    ``sbw_pole_ratio`` = integral pole / wn); self-aligning load from the front axle force
    through ``aligning_trail`` (pneumatic + caster trail, m; 0 disables) and the steering arm
    ``steering_arm`` (m; None: steering_ratio * pinion_radius, the virtual-work consistent arm).

    Plant (A): ``speed_wn`` bandwidth of the critically damped PI speed loop, rad/s;
    ``roll_lag`` first-order time constant of the lateral load transfer, s;
    ``lt_front_share`` front axle share of the lateral load transfer (None: static weight
    share lr / L); ``v_slip_min`` the smallest vx used in the slip angles, m/s.
    """

    mass: float = 1416.0
    iz: float = 1523.0
    lf: float = 1.016
    lr: float = 1.562
    cf: float = 96415.0
    cr: float = 80417.0
    mu: float = 0.85
    cg_height: float = 0.55
    track_width: float = 1.55
    steering_ratio: float = 18.0
    mf_b: float = 14.55
    mf_c: float = 1.847
    mf_e: float = 0.1
    steer_inertia: float = 0.01
    steer_damping: float = 0.025 * 180.0 / math.pi
    pinion_radius: float = 0.05
    steering_arm: float | None = None
    aligning_trail: float = 0.05
    max_wheel_angle: float = math.radians(10.0)
    max_handwheel_rate: float = math.radians(500.0)
    motor_torque_max: float = 50.0
    sbw_wn: float = 2.0 * math.pi * 12.0
    sbw_zeta: float = 0.707
    sbw_pole_ratio: float = 1.0
    speed_wn: float = 1.0
    roll_lag: float = 0.08
    lt_front_share: float | None = None
    v_slip_min: float = 1.0

    def __post_init__(self) -> None:
        for name in _POSITIVE:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ConfigError(
                    f"VehicleParams.{name}: expected a finite number > 0, got {value}"
                )
        for name in _NON_NEGATIVE:
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ConfigError(
                    f"VehicleParams.{name}: expected a finite number >= 0, got {value}"
                )
        if self.mf_c <= 1.0 or self.mf_c >= 2.0:
            raise ConfigError(f"VehicleParams.mf_c: expected 1 < C < 2 (a peak), got {self.mf_c}")
        if self.mf_e >= 1.0:
            raise ConfigError(f"VehicleParams.mf_e: expected E < 1, got {self.mf_e}")
        if self.steering_arm is not None and not self.steering_arm > 0.0:
            raise ConfigError(f"VehicleParams.steering_arm: expected > 0, got {self.steering_arm}")
        share = self.lt_front_share
        if share is not None and not 0.0 <= share <= 1.0:
            raise ConfigError(f"VehicleParams.lt_front_share: expected 0..1, got {share}")

    @classmethod
    def from_config(cls, cfg: VehicleConfig) -> VehicleParams:
        """Parameters from a scenario's ``vehicle`` section; the rest keep their defaults."""
        return cls(
            mass=cfg.mass_kg,
            iz=cfg.iz_kgm2,
            lf=cfg.lf_m,
            lr=cfg.lr_m,
            cf=cfg.cf_n_per_rad,
            cr=cfg.cr_n_per_rad,
            mu=cfg.mu,
            cg_height=cfg.cg_height_m,
            track_width=cfg.track_width_m,
            steering_ratio=cfg.steering_ratio,
        )

    @property
    def wheelbase(self) -> float:
        """L = lf + lr, m."""
        return self.lf + self.lr

    @property
    def fz_front_axle(self) -> float:
        """Static front axle load m g lr / L, N."""
        return self.mass * GRAVITY * self.lr / self.wheelbase

    @property
    def fz_rear_axle(self) -> float:
        """Static rear axle load m g lf / L, N."""
        return self.mass * GRAVITY * self.lf / self.wheelbase

    @property
    def front_load_transfer_share(self) -> float:
        """Front axle share of the lateral load transfer (``lt_front_share`` or lr / L)."""
        if self.lt_front_share is not None:
            return self.lt_front_share
        return self.lr / self.wheelbase

    @property
    def effective_steering_arm(self) -> float:
        """Steering arm used to map the kingpin moment to a rack force, m."""
        if self.steering_arm is not None:
            return self.steering_arm
        return self.steering_ratio * self.pinion_radius

    @property
    def understeer_gradient(self) -> float:
        """K = m (lr Cr - lf Cf) / (2 Cf Cr L^2), s^2/m^2, with per-tyre Cf, Cr.

        From the linear 2-DOF model: delta = (L r / vx)(1 + K vx^2) in steady state, so K > 0
        is understeer (yaw rate below the kinematic vx delta / L, growing with speed); the
        default car has K = 3.80e-4 s^2/m^2 (characteristic speed 1/sqrt(K) = 51 m/s).
        """
        cf, cr, wb = self.cf, self.cr, self.wheelbase
        return self.mass * (self.lr * cr - self.lf * cf) / (2.0 * cf * cr * wb * wb)

    def steady_yaw_rate(self, vx: float, delta: float) -> float:
        """Steady-state yaw rate of the linear 2-DOF model, rad/s: vx delta / (L (1 + K vx^2)).

        ``vx`` m/s, ``delta`` front-wheel angle, rad.
        """
        return vx * delta / (self.wheelbase * (1.0 + self.understeer_gradient * vx * vx))

    def steady_sideslip(self, vx: float, delta: float) -> float:
        """Steady-state sideslip at the CG of the linear 2-DOF model, rad.

        beta = (lr - m lf vx^2 / (2 Cr L)) delta / (L (1 + K vx^2)).  Derivation: in steady
        state the rear axle carries Fyr = m vx r lf / L = 2 Cr alpha_r with
        alpha_r = lr r / vx - beta, hence beta = r (lr / vx - m vx lf / (2 Cr L)) with r from
        :meth:`steady_yaw_rate`.  It changes sign (nose in) above sqrt(2 Cr L lr / (m lf)).
        """
        wb = self.wheelbase
        num = self.lr - self.mass * self.lf * vx * vx / (2.0 * self.cr * wb)
        return num * delta / (wb * (1.0 + self.understeer_gradient * vx * vx))
