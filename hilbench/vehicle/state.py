"""Vehicle state as published every Ts (the plant's output, the controller's measurement)."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["VehicleState"]


@dataclass(frozen=True, slots=True)
class VehicleState:
    """Plant state in the ground frame (x forward along the track, y to the left, z up).

    Units: s, m, rad, m/s, rad/s, m/s^2, N.  ``psi`` is the yaw angle (rad, 0 along +x);
    ``vx``/``vy`` are body-frame velocities at the centre of gravity; ``r`` the yaw rate;
    ``delta`` the actual front-wheel angle produced by the steer-by-wire actuator and
    ``delta_rate`` its rate; ``ay`` the lateral acceleration (body frame); ``alpha_f``,
    ``alpha_r`` axle slip angles; ``fyf``, ``fyr`` axle lateral forces.
    """

    t: float
    x: float
    y: float
    psi: float
    vx: float
    vy: float
    r: float
    delta: float
    delta_rate: float = 0.0
    ay: float = 0.0
    alpha_f: float = 0.0
    alpha_r: float = 0.0
    fyf: float = 0.0
    fyr: float = 0.0

    @property
    def beta(self) -> float:
        """Sideslip angle at the centre of gravity, rad."""
        import math

        return math.atan2(self.vy, max(self.vx, 0.1))
