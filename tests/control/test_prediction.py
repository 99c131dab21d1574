"""The condensed prediction equals a step-by-step simulation of the delayed linear model."""

from __future__ import annotations

import numpy as np
import pytest

from hilbench.control.model import ModelParams, continuous_jacobian, discretise
from hilbench.control.prediction import InputModel, predict

P = ModelParams(mass=1416, iz=1523, lf=1.016, lr=1.562, cf=96415, cr=80417)


def _simulate(
    ad: np.ndarray,
    cd: np.ndarray,
    inp: InputModel,
    x0: np.ndarray,
    past: np.ndarray,
    du: np.ndarray,
    np_: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Reference: x(j+1) = Ad x(j) + sum_i Gamma_i u(j-i) + cd, u(j) from the increments."""
    nc = du.size
    u_future = past[0] + np.cumsum(np.append(du, np.zeros(max(0, np_ - nc))))[:np_]

    def u(m: int) -> float:
        return float(u_future[m]) if m >= 0 else float(past[-m - 1])

    xs = [x0]
    ubar = []
    for j in range(np_):
        drive = sum(inp.gammas[i] * u(j - i) for i in range(inp.depth + 1))
        ubar.append(sum(inp.weights[i] * u(j - i) for i in range(inp.depth + 1)))
        xs.append(ad @ xs[-1] + drive + cd)
    return np.array(xs), np.array(ubar)


@pytest.mark.parametrize("depth", [0, 1, 3])
def test_prediction_matches_direct_simulation(depth: int) -> None:
    rng = np.random.default_rng(depth)
    x0 = np.array([0.2, 30.0, 0.03, 0.05, 0.5, 10.0])
    a, b, c = continuous_jacobian(P, x0, 0.01)
    model = discretise(a, b, c, 0.02)
    w = rng.dirichlet(np.ones(depth + 1))
    gammas = np.outer(w, model.bd) * (1 + 0.1 * rng.normal(size=(depth + 1, 1)))
    inp = InputModel(gammas=gammas, weights=w)
    vertex = InputModel(
        gammas=np.outer(np.eye(depth + 1)[-1], model.bd), weights=np.eye(depth + 1)[-1]
    )
    past = rng.normal(scale=0.02, size=depth + 2)
    np_, nc = 12, 4
    preds = predict(model, [inp, vertex], x0, past, np_, nc)
    for pred, im in zip(preds, [inp, vertex], strict=True):
        for _ in range(3):
            du = rng.normal(scale=0.005, size=nc)
            xs, ub = _simulate(model.ad, model.cd, im, x0, past, du, np_)
            np.testing.assert_allclose(pred.x0 + pred.xz @ du, xs, rtol=1e-10, atol=1e-10)
            np.testing.assert_allclose(pred.u0 + pred.uz @ du, ub, rtol=1e-10, atol=1e-12)


def test_delayed_prediction_ignores_the_decision_for_d_steps() -> None:
    x0 = np.array([0.0, 30.0, 0.0, 0.0, 0.0, 0.0])
    a, b, c = continuous_jacobian(P, x0, 0.0)
    model = discretise(a, b, c, 0.02)
    d = 3
    inp = InputModel(gammas=np.outer(np.eye(d + 1)[d], model.bd), weights=np.eye(d + 1)[d])
    (pred,) = predict(model, [inp], x0, np.zeros(d + 1), 10, 4)
    assert not np.any(pred.xz[: d + 1])  # x(1..d) do not depend on commands computed now
    assert np.any(pred.xz[d + 1])
