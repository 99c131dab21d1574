"""Lateral tyre force: simplified Magic Formula with a load-dependent cornering stiffness.

Per tyre, slip angle ``alpha`` (rad, positive gives a positive lateral force), load ``fz`` (N):

    Fy = D sin(C atan(B a - E (B a - atan(B a)))),   D = mu Fz,   B = K(Fz) / (C D)

so |Fy| peaks at exactly mu Fz and the small-slip stiffness dFy/da(0) = B C D = K(Fz).

K(Fz) is the Pacejka '89 stiffness law K(Fz) = c1 sin(2 atan(Fz / c2)) (one tyre type on all
four wheels), with (c1, c2) fitted so that K passes through the per-tyre cornering stiffnesses
cf, cr at the static front and rear tyre loads.  Because K is concave in Fz, moving load from
the inner to the outer tyre lowers the axle's stiffness and its peak force (the two tyres peak
at different slip angles), which is how lateral load transfer matters.  With a load-linear
stiffness (fixed B) an axle's force would not depend on load transfer at all.

Scalar ``math`` only: these run in the plant's inner loop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hilbench.errors import ConfigError
from hilbench.vehicle.params import VehicleParams

__all__ = ["StiffnessLaw", "magic_formula", "magic_formula_b"]


@dataclass(frozen=True, slots=True)
class StiffnessLaw:
    """Per-tyre cornering stiffness K(Fz), N/rad.

    ``kind == "pacejka89"``: K = c1 sin(2 atan(Fz / c2)) = 2 c1 u / (1 + u^2), u = Fz / c2.
    ``kind == "linear"`` (fallback when the fit is infeasible, e.g. equal axle loads or a
    stiffness per unit load that does not fall with load): K = c1 Fz, one slope per axle
    (``c1`` front, ``c2`` rear), so load transfer leaves the small-slip stiffness unchanged.
    """

    kind: str
    c1: float
    c2: float

    @classmethod
    def fit(cls, params: VehicleParams) -> StiffnessLaw:
        """Fit the law through (Fz_f0, cf) and (Fz_r0, cr), Fz per tyre at static load.

        rho = (cf / Fz_f0) / (cr / Fz_r0); c2^2 = (rho Fz_f0^2 - Fz_r0^2) / (1 - rho),
        c1 = cf (1 + u_f^2) / (2 u_f).  Defaults give c1 = 99 233 N/rad, c2 = 5 360 N.
        """
        fzf = 0.5 * params.fz_front_axle
        fzr = 0.5 * params.fz_rear_axle
        rho = (params.cf / fzf) / (params.cr / fzr)
        if abs(fzf - fzr) > 1e-6 * (fzf + fzr) and rho < 1.0 - 1e-9:
            c2_sq = (rho * fzf * fzf - fzr * fzr) / (1.0 - rho)
            if c2_sq > 0.0:
                c2 = math.sqrt(c2_sq)
                u = fzf / c2
                return cls("pacejka89", params.cf * (1.0 + u * u) / (2.0 * u), c2)
        return cls("linear", params.cf / fzf, params.cr / fzr)

    def stiffness(self, fz: float, *, front: bool = True) -> float:
        """K(Fz) per tyre, N/rad (``front`` only matters for the linear fallback)."""
        if fz <= 0.0:
            return 0.0
        if self.kind == "pacejka89":
            u = fz / self.c2
            return 2.0 * self.c1 * u / (1.0 + u * u)
        return (self.c1 if front else self.c2) * fz


def magic_formula_b(stiffness: float, fz: float, mu: float, c: float) -> float:
    """B = K / (C D) with D = mu Fz, 1/rad (0 for an unloaded tyre)."""
    d = mu * fz
    if d <= 0.0:
        return 0.0
    return stiffness / (c * d)


def magic_formula(alpha: float, fz: float, mu: float, b: float, c: float, e: float) -> float:
    """Fy = D sin(C atan(B a - E (B a - atan(B a)))), D = mu Fz; N (0 when Fz <= 0).

    ``alpha`` slip angle, rad; ``fz`` vertical load, N; ``b`` 1/rad; ``c``, ``e`` shape factors.
    """
    if fz <= 0.0:
        return 0.0
    if not (1.0 < c < 2.0):
        raise ConfigError(f"magic_formula: expected 1 < C < 2, got {c}")
    x = b * alpha
    return mu * fz * math.sin(c * math.atan(x - e * (x - math.atan(x))))
