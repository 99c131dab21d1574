"""A dense-pattern OSQP wrapper: set up once per problem shape, then update values only.

The condensed MPC problem has dense blocks whose entries can be exactly zero at some steps (for
example the first rows of a delayed prediction do not depend on the decision at all).  OSQP
needs a fixed sparsity pattern between updates, so the pattern is declared once from a mask and
the values are gathered from dense matrices in the pattern's CSC order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import osqp
import scipy.sparse as sp

from hilbench.errors import SolverError
from hilbench.scenario.model import OsqpConfig

__all__ = ["DenseQp", "QpResult"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

_OK = {int(osqp.SolverStatus.OSQP_SOLVED), int(osqp.SolverStatus.OSQP_SOLVED_INACCURATE)}


@dataclass(frozen=True, slots=True)
class QpResult:
    x: FloatArray | None
    status: str
    ok: bool
    iterations: int


def _pattern(mask: BoolArray) -> tuple[sp.csc_matrix, npt.NDArray[np.intp], npt.NDArray[np.intp]]:
    m = sp.csc_matrix(mask.astype(np.float64))
    m.sort_indices()
    cols = np.repeat(np.arange(mask.shape[1]), np.diff(m.indptr))
    return m, m.indices.astype(np.intp), cols.astype(np.intp)


class DenseQp:
    """min 1/2 z'Pz + q'z  s.t.  l <= A z <= u, with fixed patterns ``p_mask`` and ``a_mask``."""

    def __init__(self, p_mask: BoolArray, a_mask: BoolArray, settings: OsqpConfig) -> None:
        n = p_mask.shape[0]
        if p_mask.shape != (n, n) or a_mask.shape[1] != n:
            raise SolverError(f"QP shape mismatch: P {p_mask.shape}, A {a_mask.shape}")
        self.n, self.m = n, a_mask.shape[0]
        pm, self._pr, self._pc = _pattern(np.triu(p_mask))
        am, self._ar, self._ac = _pattern(a_mask)
        self._solver = osqp.OSQP()
        self._solver.setup(
            P=pm,
            q=np.zeros(n),
            A=am,
            l=np.full(self.m, -np.inf),
            u=np.full(self.m, np.inf),
            verbose=False,
            warm_starting=True,
            polishing=settings.polish,
            max_iter=settings.max_iter,
            eps_abs=settings.eps_abs,
            eps_rel=settings.eps_rel,
        )

    def solve(
        self,
        p: FloatArray,
        q: FloatArray,
        a: FloatArray,
        lo: FloatArray,
        hi: FloatArray,
        x0: FloatArray | None = None,
    ) -> QpResult:
        """Update all values and solve, warm-started from ``x0`` or the previous solution."""
        self._solver.update(q=q, l=lo, u=hi, Px=p[self._pr, self._pc], Ax=a[self._ar, self._ac])
        if x0 is not None:
            self._solver.warm_start(x=x0)
        res = self._solver.solve(raise_error=False)
        ok = res.info.status_val in _OK and res.x is not None and bool(np.all(np.isfinite(res.x)))
        return QpResult(
            x=np.asarray(res.x) if ok else None,
            status=str(res.info.status),
            ok=ok,
            iterations=int(res.info.iter),
        )
