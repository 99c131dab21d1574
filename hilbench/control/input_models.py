"""The input models of the prediction (Eq. 12-14): how the commands of the last D periods act.

* delay-free (MPC, AMPC): the newest command acts for the whole period;
* one fixed delay (the delay predictor): the command of the median age;
* uncertain (UM-AMPC): every age with its observed weight, Gamma_i of Eq. 13-14; with hard
  limits also the one-hot vertices at the smallest and largest age of positive weight.

See docs/modelling.md for the reconstruction.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import numpy.typing as npt

from hilbench.control.delay_estimator import DelayEstimator
from hilbench.control.model import NX, DiscreteModel, delayed_input_gammas
from hilbench.control.prediction import InputModel

__all__ = ["DelayModel", "input_models", "one_hot", "uncertain_model"]

FloatArray = npt.NDArray[np.float64]
DelayModel = Literal["none", "fixed", "uncertain"]


def input_models(
    kind: DelayModel,
    model: DiscreteModel,
    estimator: DelayEstimator,
    bound: int,
    *,
    hard: bool,
    ts: float,
    taylor_order: int,
) -> tuple[InputModel, FloatArray, FloatArray]:
    """The nominal input model, and the stacked (M, D+1, NX) Gammas and (M, D+1) weights
    of all models the prediction uses: the nominal one, then (UM-AMPC with hard limits)
    the one-hot vertices at the smallest and largest age of positive weight."""
    if kind == "none":
        nominal = InputModel(model.bd[None, :], np.ones(1))
    elif kind == "fixed":
        nominal = one_hot(model, estimator.median_age())
    else:
        w = estimator.age_weights(bound)
        nominal = uncertain_model(model, w, ts=ts, taylor_order=taylor_order)
        if hard and bound != 0:
            nz = np.flatnonzero(w > 0)
            lo, hi = int(nz[0]), int(nz[-1])
            ages = [lo] if hi == lo else [lo, hi]
            gammas = np.zeros((1 + len(ages), bound + 1, NX))
            weights = np.zeros((1 + len(ages), bound + 1))
            gammas[0] = nominal.gammas
            weights[0] = nominal.weights
            for m, age in enumerate(ages, start=1):
                gammas[m, age] = model.bd
                weights[m, age] = 1.0
            return nominal, gammas, weights
    return nominal, nominal.gammas[None], nominal.weights[None]


def uncertain_model(
    model: DiscreteModel, w: FloatArray, *, ts: float, taylor_order: int
) -> InputModel:
    """Gamma_i for the age weights w (Eq. 13-14): older commands act first in the period.

    The command of age i acts for theta_i = w_i Ts, after the older ones and followed by
    the younger ones for ``rest_i``: Gamma_i = e^{A rest_i} Gamma(theta_i), both by their
    truncated Taylor series, evaluated for all ages of positive weight at once (a stack
    of 6 x 6 products per series term).
    """
    if w.max() > 1 - 1e-12:
        return one_hot(model, int(w.argmax()), depth=w.size - 1)
    h = taylor_order
    ages: list[int] = []
    thetas: list[float] = []
    rests: list[float] = []
    start = 0.0
    for i, wi in zip(range(w.size - 1, -1, -1), w.tolist()[::-1], strict=True):
        theta = wi * ts
        if theta > 0:
            ages.append(i)
            thetas.append(theta)
            rests.append(ts - start - theta)
        start += theta
    gam = np.zeros((w.size, NX))
    gam[ages] = delayed_input_gammas(model.a, model.b, thetas, rests, h)
    return InputModel(gam, w)


def one_hot(model: DiscreteModel, age: int, depth: int | None = None) -> InputModel:
    """The input model of one known delay: the command of ``age`` periods acts for the whole
    period (``depth``: the stack's D, default ``age``)."""
    d = age if depth is None else depth
    g = np.zeros((d + 1, NX))
    g[age] = model.bd
    w = np.zeros(d + 1)
    w[age] = 1.0
    return InputModel(g, w)
