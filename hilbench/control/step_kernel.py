"""The controller step's arithmetic as compiled kernels (``hilbench.kernels``; numba).

The readable reference is ``model.continuous_jacobian`` + ``model.discretise`` (Eq. 1-2),
``model.delayed_input_gammas`` (Eq. 13-14), ``prediction.predict_stacked`` (Eq. 10-12) and
``PredictiveController._solve`` / ``_constraints`` (Eq. 17-18 with the Jacobi scaling); these
kernels compute the same quantities with loops over the small dense arrays instead of ~130
numpy calls (the profile of docs/benchmarks.md "Session 6": the calls, not the arithmetic,
were three quarters of a step).  Sums are accumulated in a different order than BLAS does, so
the QP data agree with the reference to rounding, not bit for bit
(tests/control/test_step_kernel.py: relative 1e-10 on every entry over closed-loop runs).

Prediction without the stacked layout: for input model m the free response X0 (j = 0..Np)
and the response G to move 0 alone are propagated; move l's response at period j is
G[j - l] (j >= l), because move l acts from period l on exactly as move 0 acts from 0.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from hilbench.kernels import njit

__all__ = [
    "build_qp_into",
    "linearise_discretise",
    "prepare",
    "uncertain_gammas",
    "uncertain_models",
]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]

_NX = 6
_VY, _VX, _PSI, _R, _Y, _X = range(_NX)


@njit
def _matmul(a: FloatArray, b: FloatArray, out: FloatArray) -> None:  # pragma: no cover
    n, k = a.shape
    m = b.shape[1]
    for i in range(n):
        for j in range(m):
            s = 0.0
            for t in range(k):
                s += a[i, t] * b[t, j]
            out[i, j] = s


@njit
def _expm(m: FloatArray) -> FloatArray:  # pragma: no cover - compiled
    """``model.expm``: scaling and squaring, degree-12 Taylor (Paterson-Stockmeyer)."""
    n = m.shape[0]
    norm = 0.0
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += abs(m[i, j])
        norm = max(norm, s)
    sq = 0
    if norm > 0.25:
        sq = max(0, math.ceil(math.log2(norm / 0.25)))
    a = m / (2.0**sq)
    coef = np.empty(13)
    f = 1.0
    for k in range(13):
        if k > 0:
            f *= k
        coef[k] = 1.0 / f
    a2 = np.empty((n, n))
    a3 = np.empty((n, n))
    a4 = np.empty((n, n))
    _matmul(a, a, a2)
    _matmul(a2, a, a3)
    _matmul(a2, a2, a4)
    blocks = np.empty((3, n, n))
    for b in range(3):
        for i in range(n):
            for j in range(n):
                eye = 1.0 if i == j else 0.0
                blocks[b, i, j] = (
                    coef[4 * b] * eye
                    + coef[4 * b + 1] * a[i, j]
                    + coef[4 * b + 2] * a2[i, j]
                    + coef[4 * b + 3] * a3[i, j]
                )
    out: FloatArray = blocks[2] + coef[12] * a4
    tmp = np.empty((n, n))
    _matmul(a4, out, tmp)
    out = blocks[1] + tmp
    _matmul(a4, out, tmp)
    out = blocks[0] + tmp
    for _ in range(sq):
        _matmul(out, out, tmp)
        out, tmp = tmp, out
    return out


@njit
def linearise_discretise(
    mp: FloatArray, x: FloatArray, u: float, ts: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:  # pragma: no cover
    """(A, B, Ad, Bd, cd): ``continuous_jacobian`` at (x, u) and ``discretise`` over ``ts``.

    ``mp`` = (mass, iz, lf, lr, cf, cr)."""
    m, iz, lf, lr = mp[0], mp[1], mp[2], mp[3]
    cf2, cr2 = 2 * mp[4], 2 * mp[5]
    vy, psi, r = x[_VY], x[_PSI], x[_R]
    vx = max(x[_VX], 1.0)
    af = u - (vy + lf * r) / vx
    ar = (lr * r - vy) / vx
    sn, cs = math.sin(psi), math.cos(psi)
    f = np.empty(_NX)
    f[0] = -vx * r + (cf2 * af + cr2 * ar) / m
    f[1] = 0.0
    f[2] = r
    f[3] = (lf * cf2 * af - lr * cr2 * ar) / iz
    f[4] = vx * sn + vy * cs
    f[5] = vx * cs - vy * sn
    a = np.zeros((_NX, _NX))
    dafdvy, dafdr, dafdvx = -1 / vx, -lf / vx, (vy + lf * r) / vx**2
    dardvy, dardr, dardvx = -1 / vx, lr / vx, -(lr * r - vy) / vx**2
    a[_VY, _VY] = (cf2 * dafdvy + cr2 * dardvy) / m
    a[_VY, _VX] = -r + (cf2 * dafdvx + cr2 * dardvx) / m
    a[_VY, _R] = -vx + (cf2 * dafdr + cr2 * dardr) / m
    a[_PSI, _R] = 1.0
    a[_R, _VY] = (lf * cf2 * dafdvy - lr * cr2 * dardvy) / iz
    a[_R, _VX] = (lf * cf2 * dafdvx - lr * cr2 * dardvx) / iz
    a[_R, _R] = (lf * cf2 * dafdr - lr * cr2 * dardr) / iz
    a[_Y, _VY], a[_Y, _VX], a[_Y, _PSI] = cs, sn, vx * cs - vy * sn
    a[_X, _VY], a[_X, _VX], a[_X, _PSI] = -sn, cs, -vx * sn - vy * cs
    b = np.zeros(_NX)
    b[_VY] = cf2 / m
    b[_R] = lf * cf2 / iz
    gen = np.zeros((_NX + 2, _NX + 2))
    for i in range(_NX):
        s = 0.0
        for j in range(_NX):
            s += a[i, j] * x[j]
        gen[i, _NX + 1] = (f[i] - s - b[i] * u) * ts
        gen[i, _NX] = b[i] * ts
        for j in range(_NX):
            gen[i, j] = a[i, j] * ts
    e = _expm(gen)
    ad = np.ascontiguousarray(e[:_NX, :_NX])
    bd = e[:_NX, _NX].copy()
    cd = e[:_NX, _NX + 1].copy()
    return a, b, ad, bd, cd


@njit
def uncertain_gammas(
    a: FloatArray, b: FloatArray, w: FloatArray, ts: float, order: int
) -> FloatArray:  # pragma: no cover - compiled
    """Gamma_i (D+1, NX) of the age weights w (``PredictiveController._uncertain`` with
    ``delayed_input_gammas``): the command of age i acts for theta_i = w_i Ts after the older
    ones, then e^{A rest_i} carries it to the end of the period (Taylor series, order h)."""
    d1 = w.size
    gam = np.zeros((d1, _NX))
    start = 0.0
    term = np.empty(_NX)
    nxt = np.empty(_NX)
    total = np.empty(_NX)
    em = np.empty((_NX, _NX))
    tm = np.empty((_NX, _NX))
    tm2 = np.empty((_NX, _NX))
    for i in range(d1 - 1, -1, -1):
        theta = w[i] * ts
        if theta <= 0:
            start += theta
            continue
        rest = ts - start - theta
        start += theta
        for r in range(_NX):
            term[r] = b[r] * theta
            total[r] = term[r]
        for k in range(1, order + 1):
            for r in range(_NX):
                s = 0.0
                for c in range(_NX):
                    s += a[r, c] * term[c]
                nxt[r] = s * theta / (k + 1)
            for r in range(_NX):
                term[r] = nxt[r]
                total[r] += term[r]
        if rest <= 0:
            for r in range(_NX):
                gam[i, r] = total[r]
            continue
        for r in range(_NX):
            for c in range(_NX):
                em[r, c] = 1.0 if r == c else 0.0
                tm[r, c] = em[r, c]
        for k in range(1, order + 2):
            _matmul(tm, a, tm2)
            for r in range(_NX):
                for c in range(_NX):
                    tm[r, c] = tm2[r, c] * (rest / k)
                    em[r, c] += tm[r, c]
        for r in range(_NX):
            s = 0.0
            for c in range(_NX):
                s += em[r, c] * total[c]
            gam[i, r] = s
    return gam


@njit
def build_qp_into(
    ad: FloatArray,
    cd: FloatArray,
    gammas: FloatArray,
    weights: FloatArray,
    x0: FloatArray,
    past: FloatArray,
    np_: int,
    nc: int,
    ref_heading: FloatArray,
    ref_y: FloatArray,
    scal: FloatArray,
    rows_x: IntArray,
    rows_u: IntArray,
    bounds: FloatArray,
    a0: FloatArray,
    lo0: FloatArray,
    hi0: FloatArray,
    p_out: FloatArray,
    q_out: FloatArray,
    a_out: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    sc_out: FloatArray,
) -> None:  # pragma: no cover - compiled
    """The scaled QP of one step into the caller's arrays (P (nz, nz), q, A of ``a0``'s
    shape, lo, hi, sc (nz); the controller keeps one set per problem shape, so a step
    allocates none): the constraint rows filled in on copies of the shape's constant rows
    ``a0``, ``lo0``, ``hi0``, and the Jacobi scaling sc.

    ``scal`` = (q_yaw, q_y, r_du, rho, hard_penalty, vx, lf, lr, u_max, last)."""
    nz = nc + 2
    a_out[:] = a0
    lo[:] = lo0
    hi[:] = hi0
    q_yaw, q_y, r_du, rho, hard_penalty = scal[0], scal[1], scal[2], scal[3], scal[4]
    vx, lf, lr, u_max, last = scal[5], scal[6], scal[7], scal[8], scal[9]
    nm, d1 = weights.shape
    d = d1 - 1
    k = min(np_, d1)
    # cumulative [Gamma, w] over age, and the constant input parts of periods 0..K
    cgw = np.zeros((nm, d1, _NX + 1))
    for m in range(nm):
        for r in range(_NX + 1):
            s = 0.0
            for i in range(d1):
                s += gammas[m, i, r] if r < _NX else weights[m, i]
                cgw[m, i, r] = s
    known = np.zeros((k + 1, nm, _NX + 1))
    for j in range(k + 1):
        for m in range(nm):
            for r in range(_NX + 1):
                if j < k:
                    s = cgw[m, j, r] * last
                    for i in range(j + 1, d1):
                        g = gammas[m, i, r] if r < _NX else weights[m, i]
                        s += past[i - j - 1] * g
                else:
                    s = cgw[m, d, r] * last
                if r < _NX:
                    s += cd[r]
                known[j, m, r] = s
    # free response X0 and move-0 response G of every model; applied input u0 and ug
    xf = np.zeros((nm, np_ + 1, _NX))
    xg = np.zeros((nm, np_ + 1, _NX))
    u0 = np.empty((nm, np_))
    ug = np.empty((nm, np_))
    for m in range(nm):
        for r in range(_NX):
            xf[m, 0, r] = x0[r]
        for j in range(np_):
            kj = j if j < k else k
            dj = j if j < d else d
            u0[m, j] = known[kj, m, _NX]
            ug[m, j] = cgw[m, dj, _NX]
            for r in range(_NX):
                s0 = known[kj, m, r]
                s1 = cgw[m, dj, r]
                for c in range(_NX):
                    s0 += ad[r, c] * xf[m, j, c]
                    s1 += ad[r, c] * xg[m, j, c]
                xf[m, j + 1, r] = s0
                xg[m, j + 1, r] = s1
    # cost: outputs psi, Y of model 0 at j = 1..Np; theta[j, o, l] = G0[j - l]
    for i in range(nz):
        q_out[i] = 0.0
        for j in range(nz):
            p_out[i, j] = 0.0
    for j in range(1, np_ + 1):
        e_psi = xf[0, j, _PSI] - ref_heading[j - 1]
        e_y = xf[0, j, _Y] - ref_y[j - 1]
        top = min(j, nc)
        for l1 in range(top):
            g1p = xg[0, j - l1, _PSI]
            g1y = xg[0, j - l1, _Y]
            q_out[l1] += 2 * (q_yaw * g1p * e_psi + q_y * g1y * e_y)
            for l2 in range(top):
                p_out[l1, l2] += 2 * (
                    q_yaw * g1p * xg[0, j - l2, _PSI] + q_y * g1y * xg[0, j - l2, _Y]
                )
    for i in range(nc):
        p_out[i, i] += 2 * r_du
    p_out[nc, nc] = 2 * rho
    p_out[nc + 1, nc + 1] = 2 * rho * hard_penalty
    # constraint rows (PredictiveController._shape's order)
    base = 2 * nc + 2
    for i in range(nc, 2 * nc):
        lo[i] = -u_max - last
        hi[i] = u_max - last
    kpts = rows_x.size
    n_lim = bounds.size
    for blk in range(n_lim):
        if blk == 0:
            m, kind = 0, 0
        else:
            m, kind = (blk - 1) // 3, 1 + (blk - 1) % 3
        row0 = base + 2 * kpts * blk
        for t in range(kpts):
            jx = rows_x[t]
            ju = rows_u[t]
            for col in range(1 + nc):
                if col == 0:
                    r_v = xf[m, jx, _R]
                    vy_v = xf[m, jx, _VY]
                    ub_v = u0[m, ju]
                else:
                    ll = col - 1
                    r_v = xg[m, jx - ll, _R] if jx >= ll else 0.0
                    vy_v = xg[m, jx - ll, _VY] if jx >= ll else 0.0
                    ub_v = ug[m, ju - ll] if ju >= ll else 0.0
                if kind == 0:
                    v = r_v * vx
                elif kind == 1:
                    v = vy_v / vx
                elif kind == 2:
                    v = ub_v - (vy_v + lf * r_v) / vx
                else:
                    v = (lr * r_v - vy_v) / vx
                if col == 0:
                    hi[row0 + t] = bounds[blk] - v
                    lo[row0 + kpts + t] = -bounds[blk] - v
                else:
                    a_out[row0 + t, col - 1] = v
                    a_out[row0 + kpts + t, col - 1] = v
    # Jacobi scaling and unit-norm rows
    for i in range(nz):
        sc_out[i] = 1.0 / math.sqrt(max(p_out[i, i], 1e-12))
    for i in range(nz):
        q_out[i] *= sc_out[i]
        for j in range(nz):
            p_out[i, j] *= sc_out[i] * sc_out[j]
    for i in range(a_out.shape[0]):
        mx = 0.0
        for j in range(nz):
            a_out[i, j] *= sc_out[j]
            mx = max(mx, abs(a_out[i, j]))
        rn = 1.0 / max(mx, 1e-9)
        for j in range(nz):
            a_out[i, j] *= rn
        lo[i] *= rn
        hi[i] *= rn


@njit
def uncertain_models(
    counts: IntArray,
    observed: int,
    floor: int,
    bound: int,
    a: FloatArray,
    b: FloatArray,
    bd: FloatArray,
    ts: float,
    order: int,
    hard: bool,
) -> tuple[FloatArray, FloatArray]:  # pragma: no cover - compiled
    """UM-AMPC's input models (``PredictiveController._input_models``, kind "uncertain"):
    the age weights of ``DelayEstimator.age_weights``, the nominal Gamma_i, and with hard
    limits the one-hot vertices at the smallest and largest age of positive weight.
    Returns (gammas (M, D+1, NX), weights (M, D+1)), model 0 the nominal one."""
    d1 = bound + 1
    w = np.zeros(d1)
    if observed == 0:
        w[min(floor, bound)] = 1.0
    else:
        for i in range(counts.size):
            w[min(i, bound)] += float(counts[i])
        total = 0.0
        for i in range(d1):
            total += w[i]
        for i in range(d1):
            w[i] = w[i] / total
    wmax = 0.0
    amax = 0
    for i in range(d1):
        if w[i] > wmax:
            wmax, amax = w[i], i
    if wmax > 1 - 1e-12:  # one-hot (_one_hot)
        nominal = np.zeros((d1, _NX))
        nominal[amax] = bd
        nw = np.zeros(d1)
        nw[amax] = 1.0
    else:
        nominal = uncertain_gammas(a, b, w, ts, order)
        nw = w
    lo_age, hi_age = -1, -1
    for i in range(d1):
        if w[i] > 0:
            if lo_age < 0:
                lo_age = i
            hi_age = i
    models = 1
    if hard and bound != 0:
        models = 2 if hi_age == lo_age else 3
    gammas = np.zeros((models, d1, _NX))
    weights = np.zeros((models, d1))
    gammas[0] = nominal
    weights[0] = nw
    if models > 1:
        gammas[1, lo_age] = bd
        weights[1, lo_age] = 1.0
    if models > 2:
        gammas[2, hi_age] = bd
        weights[2, hi_age] = 1.0
    return gammas, weights


@njit
def prepare(
    mp: FloatArray,
    x: FloatArray,
    last: float,
    ts: float,
    kind: int,
    fixed_age: int,
    counts: IntArray,
    observed: int,
    floor: int,
    bound: int,
    order: int,
    hard: bool,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:  # pragma: no cover - compiled
    """Linearise and discretise at (x, last), then the input models of ``kind`` (0: delay-free
    MPC, 1: one fixed delay of ``fixed_age`` periods, 2: UM-AMPC's uncertain models): the
    step's model work in one call.  Returns (Ad, cd, gammas (M, D+1, NX), weights (M, D+1))."""
    a, b, ad, bd, cd = linearise_discretise(mp, x, last, ts)
    if kind == 2:
        gammas, weights = uncertain_models(
            counts, observed, floor, bound, a, b, bd, ts, order, hard
        )
        return ad, cd, gammas, weights
    age = fixed_age if kind == 1 else 0
    gammas = np.zeros((1, age + 1, _NX))
    weights = np.zeros((1, age + 1))
    gammas[0, age] = bd
    weights[0, age] = 1.0
    return ad, cd, gammas, weights
