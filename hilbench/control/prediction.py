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
``predict_stacked`` is the same computation for M input models of one depth D at once, in the
layout the controller consumes: column block m of width 1 + Nc holds model m's constant part
(column 0) and its Nc gradient columns.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hilbench.control.model import NX, DiscreteModel

__all__ = [
    "InputModel",
    "Prediction",
    "StackedPrediction",
    "predict",
    "predict_stacked",
    "stacked_index",
]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]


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


@dataclass(frozen=True, slots=True)
class StackedPrediction:
    """M models' predictions in the layout the controller consumes (block m: 1 + Nc columns).

    The full layout ``xs[j, :, m*(1+Nc)]`` = x0[j] of model m and ``xs[j, :, m*(1+Nc)+1+l]`` =
    its xz[j, :, l] (j = 0..Np) is not stored: move l acts from period l on exactly as move 0
    acts from period 0 (u(j) = u(-1) + sum_{l<=min(j,Nc-1)} du_l), so xz[j, :, l] =
    xz[j-l, :, 0] for j >= l and 0 before.  ``xr`` holds only x0 and the response to move 0 of
    each model (columns 2m, 2m+1), plus one zero row at index Np+1 that the gathers use for
    the zero entries; ``take(index)`` gathers any part of the full layout with an index from
    ``stacked_index``.  ``us[j]`` holds u0[j] and uz[j, :] of each model in the full layout
    (j = 0..Np-1).
    """

    xr: FloatArray  # (Np+2, NX, 2M); row Np+1 is zero
    us: FloatArray  # (Np, M (1+Nc))
    models: int
    nc: int

    def take(self, index: IntArray) -> FloatArray:
        """Entries of the full layout at ``index`` (from ``stacked_index``)."""
        return np.asarray(self.xr.reshape(-1).take(index), dtype=np.float64)

    @property
    def xs(self) -> FloatArray:
        """The full layout, (Np+1, NX, M (1+Nc)) (a gathered copy)."""
        np_ = self.xr.shape[0] - 2
        return self.take(
            stacked_index(np_, self.nc, self.models, tuple(range(np_ + 1)), tuple(range(NX)))
        )


@functools.lru_cache(maxsize=256)
def stacked_index(
    np_: int,
    nc: int,
    nm: int,
    rows: tuple[int, ...],
    states: tuple[int, ...],
    models: int | None = None,
) -> IntArray:
    """Index into ``StackedPrediction.xr`` (flat) of ``xs[rows][:, states][:, :, :W]``.

    Shape (len(rows), len(states), W) with W = ``models`` (default all M) times (1 + Nc):
    column m (1+Nc) of row j is xr[j, s, 2m], column m (1+Nc) + 1 + l is xr[j-l, s, 2m+1]
    for j >= l and the zero row (index Np+1) for j < l.
    """
    n2 = 2 * nm
    mo = nm if models is None else models
    j = np.asarray(rows, dtype=np.intp)[:, None, None, None]
    s = np.asarray(states, dtype=np.intp)[None, :, None, None]
    m = np.arange(mo)[None, None, :, None]
    c = np.arange(1 + nc)[None, None, None, :]
    src_row = np.where(c == 0, j, j - (c - 1))
    src_row = np.where(src_row < 0, np_ + 1, src_row)
    col = 2 * m + np.minimum(c, 1)
    idx = ((src_row * NX + s) * n2 + col).reshape(len(rows), len(states), mo * (1 + nc))
    out = np.ascontiguousarray(idx, dtype=np.intp)
    out.setflags(write=False)
    return out


@functools.lru_cache(maxsize=256)
def _cumulative_index(np_: int, nc: int, n_rows: int) -> IntArray:
    """Row of ``ext`` (cumulative sums with a leading zero row) for each (j, l)."""
    jl = np.arange(np_)[:, None] - np.arange(nc)[None, :]
    idx = np.asarray(np.clip(jl, -1, n_rows - 1) + 1, dtype=np.intp)
    idx.setflags(write=False)
    return idx


def _cumulative(rows: FloatArray, np_: int, nc: int) -> FloatArray:
    """out[j, l] = sum_{i=0}^{j-l} rows[i] for 0 <= j-l, else 0; shape (Np, Nc, *rows.shape[1:])."""
    cum = np.cumsum(rows, axis=0)
    ext = np.concatenate([np.zeros((1, *rows.shape[1:])), cum], axis=0)
    return np.asarray(ext[_cumulative_index(np_, nc, rows.shape[0])], dtype=np.float64)


@functools.lru_cache(maxsize=256)
def _drive_index(np_: int, nc: int, nm: int, d1: int) -> IntArray:
    """Where each entry of the (Np, NX+1, M (1+Nc)) drive array comes from (see below).

    The source vector is [0, cgw.ravel(), known.ravel()] with cgw (M, D+1, NX+1) the
    cumulative sums over age of [Gamma_i, w_i] and known (K+1, M, NX+1) the constant input
    parts of periods 0..K-1 and of every later period (K = min(Np, D+1)).  Row NX of the
    drive array is the applied input u_bar, rows 0..NX-1 the state drive.
    """
    w1 = NX + 1
    k = min(np_, d1)
    off_k = 1 + nm * d1 * w1
    j = np.arange(np_)[:, None, None, None]  # period
    r = np.arange(w1)[None, :, None, None]  # state row (NX: the input)
    m = np.arange(nm)[None, None, :, None]  # model
    c = np.arange(1 + nc)[None, None, None, :]  # 0: constant part, 1 + l: move l
    jl = j - (c - 1)
    grad = np.where(jl < 0, 0, 1 + (m * d1 + np.minimum(jl, d1 - 1)) * w1 + r)
    const = off_k + (np.minimum(j, k) * nm + m) * w1 + r
    idx = np.where(c == 0, const, grad).reshape(np_, w1, nm * (1 + nc))
    out = np.ascontiguousarray(idx, dtype=np.intp)
    out.setflags(write=False)
    return out


def predict_stacked(
    model: DiscreteModel,
    gammas: FloatArray,
    weights: FloatArray,
    x0: FloatArray,
    past: FloatArray,
    np_: int,
    nc: int,
) -> StackedPrediction:
    """Affine predictions of M input models of one depth D (one shared recursion).

    ``gammas`` (M, D+1, NX) and ``weights`` (M, D+1) are the models' Gamma_i and age weights;
    ``past[i]`` is u(-1-i), i = 0..D.  The constant input part of period j is
    u_known(j) = sum_{i<=j} g_i u(-1) + sum_{i>j} g_i u(j-i) (ages i <= j are commands computed
    now, whose constant part is u(-1)), the gradient part the cumulative sum of Gamma over the
    moves already made.  Gamma and w are handled together as NX+1 columns, and the drive of
    every period is gathered with one precomputed index.  The state recursion
    x(j+1) = Ad x(j) + drive(j) advances only x0 and the response to move 0 of each model (2M
    columns; move l's response is that one shifted by l periods, ``StackedPrediction``) with
    one 6 x 6 matrix product per period, into preallocated rows.
    """
    nm, d1 = weights.shape
    d = d1 - 1
    last = past[0]
    gw = np.concatenate([gammas, weights[:, :, None]], axis=2)  # (M, D+1, NX+1)
    cgw = np.cumsum(gw, axis=1)  # cgw[m, j] = sum of gw[m, :j+1] (sequential order)
    k = min(np_, d1)
    known = np.empty((k + 1, nm, NX + 1))
    for j in range(k):
        # ages i <= j are future commands (constant part u(-1)); ages i > j are past[i-j-1]
        known[j] = cgw[:, j] * last + past[: d - j] @ gw[:, j + 1 :]
    known[k] = cgw[:, -1] * last  # every period from K on
    known[:, :, :NX] += model.cd
    src = np.concatenate(([0.0], cgw.ravel(), known.ravel()))
    u_idx, drive_idx = _split_drive_index(np_, nc, nm, d1)
    us = src.take(u_idx)  # (Np, M (1+Nc)): u_bar in the full layout
    # only x0 and the response to move 0 are propagated (the other moves' responses are its
    # shifts, StackedPrediction): columns 2m, 2m+1 of model m
    drive_n = src.take(drive_idx)  # (Np, NX, 2M)
    start = np.zeros((NX, 2 * nm))
    start[:, 0::2] = x0[:, None]
    xr = _propagate(model.ad, start, drive_n)
    return StackedPrediction(xr=xr, us=us, models=nm, nc=nc)


def _block_size(np_: int) -> int:
    """Periods per block of ``_propagate``: about sqrt(2 Np / 3) minimises its numpy calls
    (~3 B for the powers and the fill, ~2 Np / B for the recursion)."""
    return max(1, min(8, round(math.sqrt(2.0 * np_ / 3.0))))


def _propagate(ad: FloatArray, start: FloatArray, drive: FloatArray) -> FloatArray:
    """x(j+1) = Ad x(j) + drive(j), x(0) = start, j = 0..Np-1, in blocks of B periods.

    The sequential recursion costs two numpy calls per period; in blocks,
    x((b+1)B) = Ad^B x(bB) + sum_{l<B} Ad^(B-1-l) drive(bB+l) advances B periods with two
    calls (the sums for all blocks in one batched product), and the B-1 states inside every
    block then follow for all blocks at once.  The same states to rounding (the products are
    associated differently; tests compare with the sequential recursion).  Returns
    (Np+2, NX, W): rows 0..Np, then the zero row Np+1 that ``StackedPrediction`` gathers from.
    """
    np_, n, w = drive.shape
    bsz = _block_size(np_)
    nb = -(-np_ // bsz)
    mm = np.matmul
    if nb * bsz != np_:
        padded = np.zeros((nb * bsz, n, w))
        padded[:np_] = drive
        drive = padded
    blocks = drive.reshape(nb, bsz, n, w)
    # powers Ad^(B-1) .. Ad^0, newest first, for the block sums; Ad^B for the recursion
    pw = np.empty((bsz, n, n))
    pw[bsz - 1] = np.eye(n)
    for i in range(bsz - 2, -1, -1):
        mm(ad, pw[i + 1], out=pw[i])
    ad_b = mm(ad, pw[0])
    sums = mm(pw, blocks).sum(axis=1)  # (nb, n, w)
    full = np.empty((nb + 1, bsz, n, w))  # full[b, i] = x(bB + i)
    full[0, 0] = start
    heads = full[:, 0]  # a view: x(bB), b = 0..nb
    for b in range(nb):
        np.add(mm(ad_b, heads[b]), sums[b], out=heads[b + 1])
    for i in range(1, bsz):
        np.add(mm(ad, full[:nb, i - 1]), blocks[:, i - 1], out=full[:nb, i])
    xr = np.empty((np_ + 2, n, w))
    xr[: np_ + 1] = full.reshape(-1, n, w)[: np_ + 1]
    xr[np_ + 1] = 0.0
    return xr


@functools.lru_cache(maxsize=256)
def _split_drive_index(np_: int, nc: int, nm: int, d1: int) -> tuple[IntArray, IntArray]:
    """``_drive_index`` split: the u_bar row (Np, M (1+Nc)) and the state drive of columns
    m (1+Nc) and m (1+Nc) + 1 (x0 and move 0 of each model), (Np, NX, 2M)."""
    full = _drive_index(np_, nc, nm, d1)
    w = 1 + nc
    cols = np.sort(np.concatenate([np.arange(nm) * w, np.arange(nm) * w + 1]))
    u_idx = np.ascontiguousarray(full[:, NX])
    drive_idx = np.ascontiguousarray(full[:, :NX][:, :, cols])
    u_idx.setflags(write=False)
    drive_idx.setflags(write=False)
    return u_idx, drive_idx


def predict(
    model: DiscreteModel,
    inputs: list[InputModel],
    x0: FloatArray,
    past: FloatArray,
    np_: int,
    nc: int,
) -> list[Prediction]:
    """Affine predictions over ``np_`` periods for each input model (one shared recursion).

    ``past[i]`` is u(-1-i), i = 0..D.  Models of different depth are zero-padded to the
    deepest (a zero Gamma and weight for an age changes nothing); see ``predict_stacked``.
    """
    d1 = max(inp.weights.size for inp in inputs)
    nm = len(inputs)
    gammas = np.zeros((nm, d1, NX))
    weights = np.zeros((nm, d1))
    for m, inp in enumerate(inputs):
        gammas[m, : inp.weights.size] = inp.gammas
        weights[m, : inp.weights.size] = inp.weights
    padded = np.zeros(max(d1 + 1, past.size))
    padded[: past.size] = past
    sp = predict_stacked(model, gammas, weights, x0, padded, np_, nc)
    width = 1 + nc
    xs = sp.xs
    return [
        Prediction(
            x0=xs[:, :, m * width],
            xz=xs[:, :, m * width + 1 : (m + 1) * width],
            u0=sp.us[:, m * width],
            uz=sp.us[:, m * width + 1 : (m + 1) * width],
        )
        for m in range(nm)
    ]
