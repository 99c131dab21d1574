"""Magic Formula tyre and its load-dependent stiffness law."""

from __future__ import annotations

import dataclasses
import math

import pytest

from hilbench.vehicle import StiffnessLaw, VehicleParams, magic_formula, magic_formula_b


def _peak(fz: float, mu: float, b: float) -> float:
    p = VehicleParams()
    alphas = [i * 1e-4 for i in range(-3000, 3001)]  # -0.3 .. 0.3 rad
    return max(abs(magic_formula(a, fz, mu, b, p.mf_c, p.mf_e)) for a in alphas)


@pytest.mark.parametrize("fz", [2500.0, 5000.0])
@pytest.mark.parametrize("mu", [0.85, 0.4])
def test_force_saturates_at_mu_fz(fz: float, mu: float) -> None:
    p = VehicleParams()
    law = StiffnessLaw.fit(p)
    b = magic_formula_b(law.stiffness(fz), fz, mu, p.mf_c)
    assert _peak(fz, mu, b) == pytest.approx(mu * fz, rel=0.01)
    assert _peak(fz, mu, b) <= mu * fz * (1.0 + 1e-12)


def test_small_slip_stiffness_and_odd_symmetry() -> None:
    p = VehicleParams()
    law = StiffnessLaw.fit(p)
    fz = 4000.0
    b = magic_formula_b(law.stiffness(fz), fz, p.mu, p.mf_c)
    a = 1e-5
    slope = magic_formula(a, fz, p.mu, b, p.mf_c, p.mf_e) / a
    assert slope == pytest.approx(law.stiffness(fz), rel=1e-6)
    assert magic_formula(-0.05, fz, p.mu, b, p.mf_c, p.mf_e) == pytest.approx(
        -magic_formula(0.05, fz, p.mu, b, p.mf_c, p.mf_e)
    )
    assert magic_formula(0.05, 0.0, p.mu, b, p.mf_c, p.mf_e) == 0.0


def test_stiffness_law_passes_through_cf_and_cr() -> None:
    p = VehicleParams()
    law = StiffnessLaw.fit(p)
    assert law.kind == "pacejka89"
    assert law.stiffness(0.5 * p.fz_front_axle) == pytest.approx(p.cf, rel=1e-9)
    assert law.stiffness(0.5 * p.fz_rear_axle) == pytest.approx(p.cr, rel=1e-9)
    assert law.c1 == pytest.approx(99237.0, rel=1e-3)
    assert law.c2 == pytest.approx(5357.0, rel=1e-3)
    # B at the front static load is the CarSim value 14.55 within 0.5 %.
    fzf = 0.5 * p.fz_front_axle
    assert magic_formula_b(p.cf, fzf, p.mu, p.mf_c) == pytest.approx(p.mf_b, rel=5e-3)


def test_linear_fallback_when_loads_are_equal() -> None:
    p = dataclasses.replace(VehicleParams(), lf=1.289, lr=1.289)
    law = StiffnessLaw.fit(p)
    assert law.kind == "linear"
    assert law.stiffness(0.5 * p.fz_front_axle, front=True) == pytest.approx(p.cf)
    assert law.stiffness(0.5 * p.fz_rear_axle, front=False) == pytest.approx(p.cr)


def test_load_transfer_lowers_axle_peak() -> None:
    """Two tyres at Fz0 +- dFz peak at different slips: the axle's peak drops below mu 2 Fz0."""
    p = VehicleParams()
    law = StiffnessLaw.fit(p)
    fz0, dfz = 0.5 * p.fz_front_axle, 2000.0

    def axle(alpha: float, shift: float) -> float:
        total = 0.0
        for fz in (fz0 + shift, fz0 - shift):
            b = magic_formula_b(law.stiffness(fz), fz, p.mu, p.mf_c)
            total += magic_formula(alpha, fz, p.mu, b, p.mf_c, p.mf_e)
        return total

    alphas = [i * 2e-4 for i in range(1, 1500)]
    even = max(axle(a, 0.0) for a in alphas)
    shifted = max(axle(a, dfz) for a in alphas)
    assert even == pytest.approx(2.0 * p.mu * fz0, rel=1e-3)
    assert shifted < 0.99 * even
    # and the small-slip axle stiffness drops too (concave K(Fz)).
    assert axle(1e-5, dfz) < axle(1e-5, 0.0) * (1.0 - 0.02)
    assert math.isfinite(shifted)
