"""The steady-state references written in docs/metrics.md match the linear 2-DOF model."""

from __future__ import annotations

import numpy as np
import pytest

# The default vehicle (docs/plant.md, "Parameters"): total mass, axle geometry, per-tyre stiffness
M, IZ, LF, LR, CF, CR = 1416.0, 1523.0, 1.016, 1.562, 96415.0, 80417.0
L = LF + LR
K = M * (LR * CR - LF * CF) / (2 * CF * CR * L**2)  # understeer gradient, s^2/m^2


def yaw_rate_ref(vx: float, delta: float) -> float:
    """Eq. 6 (reconstructed): w_ref = Vx delta / (L (1 + K Vx^2))."""
    return vx * delta / (L * (1 + K * vx**2))


def sideslip_ref(vx: float, delta: float) -> float:
    """beta_ref = delta (lr / L - m lf Vx^2 / (2 Cr L^2)) / (1 + K Vx^2)."""
    return delta * (LR / L - M * LF * vx**2 / (2 * CR * L**2)) / (1 + K * vx**2)


def _steady_state(vx: float, delta: float) -> tuple[float, float]:
    """Solve the linear bicycle model (two tyres per axle) for vy' = r' = 0: (vy, r)."""
    cf, cr = 2 * CF, 2 * CR  # axle stiffness
    # m (vy' + vx r) = cf (delta - (vy + lf r)/vx) + cr (-(vy - lr r)/vx)
    # iz r'          = lf cf (delta - (vy + lf r)/vx) - lr cr (-(vy - lr r)/vx)
    a = np.array(
        [
            [(cf + cr) / vx, M * vx + (LF * cf - LR * cr) / vx],
            [(LF * cf - LR * cr) / vx, (LF**2 * cf + LR**2 * cr) / vx],
        ]
    )
    b = np.array([cf * delta, LF * cf * delta])
    vy, r = np.linalg.solve(a, b)
    return float(vy), float(r)


@pytest.mark.parametrize("kmh", [20.0, 72.0, 80.0, 120.0])
@pytest.mark.parametrize("delta", [-0.05, 0.01, 0.1])
def test_references_match_bicycle_steady_state(kmh: float, delta: float) -> None:
    vx = kmh / 3.6
    vy, r = _steady_state(vx, delta)
    assert yaw_rate_ref(vx, delta) == pytest.approx(r, rel=1e-12)
    assert sideslip_ref(vx, delta) == pytest.approx(vy / vx, rel=1e-12)


def test_understeer_gradient_value() -> None:
    k = K
    assert k > 0  # lr Cr > lf Cf: understeer
    assert k == pytest.approx(3.8e-4, rel=0.01)
    assert k * (120 / 3.6) ** 2 == pytest.approx(0.422, rel=0.01)  # w_ref 30 % below kinematic
