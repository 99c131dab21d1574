"""Closed loop on the controller's own (linear-tyre) model, and the never-NaN fallback."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hilbench.control.model import ModelParams, continuous_jacobian
from hilbench.control.registry import make_controller
from hilbench.delay.types import ArrivalReport, DelayFeedback, LatchReport
from hilbench.scenario.model import ControllerConfig, DaqpConfig, OsqpConfig
from hilbench.vehicle.state import VehicleState

from .conftest import SinePath

TS = 0.02


def _closed_loop(
    kind: str,
    path: SinePath,
    params: ModelParams,
    *,
    delay: int = 0,
    cfg: ControllerConfig | None = None,
    periods: int = 250,
) -> tuple[float, object]:
    """Linear-tyre 3-DOF plant (the controller's own model, integrated by RK4) at 20 m/s."""
    ctl = make_controller(
        cfg or ControllerConfig.model_validate({"kind": kind}),
        track=path,
        params=params,
        ts=TS,
        mu=0.85,
    )
    x = np.array([0.0, 20.0, 0.0, 0.0, 0.0, path.x_start])
    sent: list[float] = []
    worst = 0.0

    def f(xx: np.ndarray, u: float) -> np.ndarray:
        a, b, c = continuous_jacobian(params, xx, u)
        out: np.ndarray = a @ xx + b * u + c
        return out

    for k in range(periods):
        st = VehicleState(t=k * TS, x=x[5], y=x[4], psi=x[2], vx=x[1], vy=x[0], r=x[3], delta=0.0)
        fb = DelayFeedback()
        if delay and k - 1 - delay >= 0:
            j = k - 1 - delay
            arrived = (k - 1) * TS - 0.001
            fb = DelayFeedback(
                arrivals=(ArrivalReport(j, j * TS, arrived),),
                latches=(LatchReport((k - 1) * TS, j, j * TS, arrived),),
            )
        out = ctl.step(st, fb)
        assert math.isfinite(out.delta)
        sent.append(out.delta)
        u = sent[k - delay] if k - delay >= 0 else 0.0
        for _ in range(4):
            h = TS / 4
            k1 = f(x, u)
            k2 = f(x + h / 2 * k1, u)
            k3 = f(x + h / 2 * k2, u)
            k4 = f(x + h * k3, u)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        worst = max(worst, abs(float(path.y(x[5])) - x[4]))
    return worst, ctl


@pytest.mark.parametrize("kind", ["mpc", "ampc", "um-ampc", "delay-predictor"])
def test_every_controller_tracks_a_smooth_path(
    kind: str, path: SinePath, params: ModelParams
) -> None:
    worst, ctl = _closed_loop(kind, path, params)
    assert worst < 0.15
    assert ctl.failures == 0  # type: ignore[attr-defined]


@pytest.mark.slow
def test_delay_aware_controllers_beat_mpc_under_constant_delay(
    path: SinePath, params: ModelParams
) -> None:
    mpc, _ = _closed_loop("mpc", path, params, delay=4)
    pred, _ = _closed_loop("delay-predictor", path, params, delay=4)
    um, _ = _closed_loop("um-ampc", path, params, delay=4)
    assert pred < mpc
    assert um < mpc


@pytest.mark.parametrize("solver", ["daqp", "osqp"])
def test_iteration_limit_falls_back_to_the_shifted_plan(
    solver: str, path: SinePath, params: ModelParams
) -> None:
    good = ControllerConfig.model_validate({"kind": "mpc", "solver": solver})
    ctl = make_controller(good, track=path, params=params, ts=TS, mu=0.85)
    st = VehicleState(t=0.0, x=10.0, y=0.5, psi=0.0, vx=20.0, vy=0.0, r=0.0, delta=0.0)
    first = ctl.step(st, DelayFeedback())
    assert not first.failed
    plan = ctl._plan  # white-box check of the fallback source
    assert plan is not None
    # now starve the solver: one ADMM iteration never meets OSQP's tolerances, and one
    # active-set iteration cannot find this step's active set (the rate limits bind)
    starved: dict[str, object] = (
        {"osqp": OsqpConfig(max_iter=1)} if solver == "osqp" else {"daqp": DaqpConfig(iter_limit=1)}
    )
    ctl.cfg = good.model_copy(update=starved)
    ctl._qps.clear()
    out = ctl.step(st, DelayFeedback())
    assert out.failed
    assert "max" in out.status.lower()
    assert ctl.failures == 1
    assert out.delta == pytest.approx(first.delta + plan[1])
    failed = 1
    for _ in range(10):  # keeps falling back (or, once warm, may converge), never NaN
        out = ctl.step(st, DelayFeedback())
        failed += out.failed
        assert math.isfinite(out.delta)
        assert abs(out.delta) <= math.radians(10) + 1e-12
    assert ctl.failures == failed
    assert failed >= 5


@pytest.mark.parametrize("solver", ["daqp", "osqp"])
def test_infeasible_constraints_fall_back_and_count(
    solver: str, path: SinePath, params: ModelParams
) -> None:
    # the last command sent lies far outside the angle limit and the increments are bounded:
    # no increment sequence can bring it back inside within Nc steps, so the QP is primal
    # infeasible (the state limits and a_y are soft and cannot cause this)
    cfg = ControllerConfig.model_validate({"kind": "mpc", "solver": solver, "np": 20, "nc": 5})
    ctl = make_controller(cfg, track=path, params=params, ts=TS, mu=0.85)
    ctl._past[0] = 0.5  # white-box: 0.5 rad sent before, limit 0.1745 rad
    st = VehicleState(t=0.0, x=10.0, y=0.0, psi=0.0, vx=20.0, vy=0.0, r=0.0, delta=0.0)
    out = ctl.step(st, DelayFeedback())
    assert out.failed
    assert "infeasible" in out.status.lower()
    assert out.delta == pytest.approx(math.radians(10))  # held, then clipped to the limit
    assert ctl.failures == 1


def test_both_backends_solve_the_same_problem(path: SinePath, params: ModelParams) -> None:
    """DAQP (the default, exact) and OSQP (ADMM, eps 1e-4) give the same closed loop to the
    accuracy OSQP's tolerances allow."""
    osqp_cfg = ControllerConfig.model_validate({"kind": "mpc", "solver": "osqp"})
    w_osqp, c_osqp = _closed_loop("mpc", path, params, cfg=osqp_cfg)
    w_daqp, c_daqp = _closed_loop("mpc", path, params)
    assert ControllerConfig().solver == "daqp"
    assert c_daqp.failures == 0 and c_osqp.failures == 0  # type: ignore[attr-defined]
    assert abs(w_daqp - w_osqp) < 0.01
