"""The prediction model: Jacobian, exact discretisation, Eq. 13-14 input integrals."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import scipy.linalg as sl

from hilbench.control.model import (
    NX,
    ModelParams,
    continuous_jacobian,
    discretise,
    expm,
    input_gamma,
)

P = ModelParams(mass=1416, iz=1523, lf=1.016, lr=1.562, cf=96415, cr=80417)
X0 = np.array([0.3, 30.0, 0.05, 0.1, 1.0, 20.0])


def _f(x: np.ndarray, u: float) -> np.ndarray:
    a, b, c = continuous_jacobian(P, x, u)
    out: np.ndarray = a @ x + b * u + c  # equals f(x, u) at the linearisation point
    return out


def test_affine_model_is_exact_at_the_operating_point() -> None:
    a, b, c = continuous_jacobian(P, X0, 0.02)
    vy, vx, _, r = X0[:4]
    af = 0.02 - (vy + P.lf * r) / vx
    ar = (P.lr * r - vy) / vx
    vy_dot = -vx * r + 2 * (P.cf * af + P.cr * ar) / P.mass
    assert (a @ X0 + b * 0.02 + c)[0] == pytest.approx(vy_dot, rel=1e-12)


def test_jacobian_matches_finite_differences() -> None:
    u0 = 0.02
    a, b, _ = continuous_jacobian(P, X0, u0)

    def f_true(x: np.ndarray, u: float) -> np.ndarray:
        aa, bb, cc = continuous_jacobian(P, x, u)
        out: np.ndarray = aa @ x + bb * u + cc
        return out

    h = 1e-6
    for i in range(NX):
        e = np.zeros(NX)
        e[i] = h
        fd = (f_true(X0 + e, u0) - f_true(X0 - e, u0)) / (2 * h)
        np.testing.assert_allclose(a[:, i], fd, rtol=1e-5, atol=1e-6)
    fdu = (f_true(X0, u0 + h) - f_true(X0, u0 - h)) / (2 * h)
    np.testing.assert_allclose(b, fdu, rtol=1e-6, atol=1e-8)


@pytest.mark.parametrize("scale", [0.01, 0.3, 2.0, 10.0])
def test_expm_matches_scipy(scale: float) -> None:
    m = np.random.default_rng(3).normal(size=(8, 8)) * scale
    np.testing.assert_allclose(expm(m), sl.expm(m), rtol=1e-11, atol=1e-12)


def test_zoh_discretisation_equals_integrated_linear_ode() -> None:
    a, b, c = continuous_jacobian(P, X0, 0.01)
    d = discretise(a, b, c, 0.02)
    x, u = X0.copy(), 0.015
    n = 2000
    h = 0.02 / n
    for _ in range(n):  # RK4 on the affine linear ODE
        k1 = a @ x + b * u + c
        k2 = a @ (x + h / 2 * k1) + b * u + c
        k3 = a @ (x + h / 2 * k2) + b * u + c
        k4 = a @ (x + h * k3) + b * u + c
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    np.testing.assert_allclose(d.ad @ X0 + d.bd * u + d.cd, x, rtol=1e-9, atol=1e-9)


def test_taylor_input_integral_converges_with_order() -> None:
    a, b, _ = continuous_jacobian(P, X0, 0.0)
    exact = input_gamma(a, b, 0.02, None)
    errs = [np.max(np.abs(input_gamma(a, b, 0.02, h) - exact)) for h in range(5)]
    assert all(e2 < e1 for e1, e2 in itertools.pairwise(errs))
    assert errs[2] < 5e-3 * np.max(np.abs(exact))  # h = 2 (the default): 0.3 % here
    assert errs[4] < 1e-5 * np.max(np.abs(exact))
    d = discretise(a, b, np.zeros(NX), 0.02)
    np.testing.assert_allclose(exact, d.bd, rtol=1e-10, atol=1e-12)
    assert not np.any(input_gamma(a, b, 0.0, 2))
