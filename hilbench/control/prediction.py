"""Condensed prediction with a delayed, uncertain input (Eq. 10-13 in one mechanism).

Over one controller period the input that acts on the vehicle is not necessarily the command
computed now: with network delay and the SBW latch, the active command is one of
u(k), u(k-1), ..., u(k-D) (Eq. 11's augmented state holds the past ones).  We write the
one-step model as

    x(j+1) = Ad x(j) + sum_{i=0}^{D} Gamma_i u(j-i) + cd,                       (Eq. 12)

with Gamma_i the part of the period in which the command of age i is expected to be active
(Eq. 13; computed by ``hilbench.control.model.input_gamma``).  ``Gamma = [Bd]`` is the
delay-free MPC of Eq. 4; ``Gamma_d = Bd`` alone is a fixed-delay predictor; a weighted set is
UM-AMPC's nominal uncertain model.  The decision vector is z = [du_0 .. du_{Nc-1}, eps], with
u(j) = u(-1) + sum_{l<=min(j,Nc-1)} du_l.

``predict`` returns every predicted state as an affine function of z:
x(j) = x0[j] + xz[j] @ z[:Nc] for j = 0..Np, and the applied input u_bar(j) likewise.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hilbench.control.model import NX, DiscreteModel

__all__ = ["InputModel", "Prediction", "predict"]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class InputModel:
    """Which past commands act in a period: ``gammas[i]`` (NX) and ``weights[i]`` for age i."""

    gammas: FloatArray  # (D+1, NX)
    weights: FloatArray  # (D+1,), sums to 1

    @property
    def depth(self) -> int:
        return int(self.weights.size) - 1


@dataclass(frozen=True, slots=True)
class Prediction:
    x0: FloatArray  # (Np+1, NX)
    xz: FloatArray  # (Np+1, NX, Nc)
    u0: FloatArray  # (Np,) applied input, constant part
    uz: FloatArray  # (Np, Nc)


def _cumulative(rows: FloatArray, np_: int, nc: int) -> FloatArray:
    """out[j, l] = sum_{i=0}^{j-l} rows[i] for 0 <= j-l, else 0; shape (Np, Nc, *rows.shape[1:])."""
    cum = np.cumsum(rows, axis=0)
    ext = np.concatenate([np.zeros((1, *rows.shape[1:])), cum], axis=0)
    return np.asarray(ext[_cumulative_index(np_, nc, rows.shape[0])], dtype=np.float64)


@functools.lru_cache(maxsize=256)
def _cumulative_index(np_: int, nc: int, n_rows: int) -> npt.NDArray[np.intp]:
    """Row of ``ext`` (cumulative sums with a leading zero row) for each (j, l)."""
    jl = np.arange(np_)[:, None] - np.arange(nc)[None, :]
    idx = np.asarray(np.clip(jl, -1, n_rows - 1) + 1, dtype=np.intp)
    idx.setflags(write=False)
    return idx


def _known_input(inp: InputModel, past: FloatArray, np_: int) -> tuple[FloatArray, FloatArray]:
    """Constant part of the applied input in each period (Gamma-weighted and plain)."""
    d = inp.depth
    g, w = inp.gammas, inp.weights
    k = min(np_, d + 1)
    known_g = np.empty((np_, NX))
    known_u = np.empty(np_)
    last = past[0]
    cg, cw = np.cumsum(g, axis=0), np.cumsum(w)  # cg[j] = sum of g[:j+1] (same order)
    for j in range(k):
        # ages i <= j are future commands (constant part u(-1)); ages i > j are past[i-j-1]
        known_g[j] = cg[j] * last + past[: d - j] @ g[j + 1 :]
        known_u[j] = cw[j] * last + past[: d - j] @ w[j + 1 :]
    known_g[k:] = cg[-1] * last
    known_u[k:] = cw[-1] * last
    return known_g, known_u


def predict(
    model: DiscreteModel,
    inputs: list[InputModel],
    x0: FloatArray,
    past: FloatArray,
    np_: int,
    nc: int,
) -> list[Prediction]:
    """Affine predictions over ``np_`` periods for each input model (one shared recursion).

    ``past[i]`` is u(-1-i), i = 0..D.  All models share the linearisation, so their state
    recursions are stacked column-wise and advanced by one matrix product per period.
    """
    nm = len(inputs)
    width = 1 + nc
    drive = np.empty((np_, NX, nm * width))
    uks: list[FloatArray] = []
    uzs: list[FloatArray] = []
    for m, inp in enumerate(inputs):
        kg, ku = _known_input(inp, past, np_)
        drive[:, :, m * width] = kg + model.cd
        drive[:, :, m * width + 1 : (m + 1) * width] = _cumulative(inp.gammas, np_, nc).transpose(
            0, 2, 1
        )
        uks.append(ku)
        uzs.append(_cumulative(inp.weights, np_, nc))
    xs = np.empty((np_ + 1, NX, nm * width))
    xs[0] = 0.0
    xs[0, :, 0::width] = x0[:, None]
    ad = model.ad
    for j in range(np_):
        xs[j + 1] = ad @ xs[j] + drive[j]
    return [
        Prediction(
            x0=xs[:, :, m * width],
            xz=xs[:, :, m * width + 1 : (m + 1) * width],
            u0=uks[m],
            uz=uzs[m],
        )
        for m in range(nm)
    ]
