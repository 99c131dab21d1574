"""A dense-pattern OSQP wrapper: set up once per problem shape, then update values only.

The condensed MPC problem has dense blocks whose entries can be exactly zero at some steps (for
example the first rows of a delayed prediction do not depend on the decision at all).  OSQP
needs a fixed sparsity pattern between updates, so the pattern is declared once from a mask and
the values are gathered from dense matrices in the pattern's CSC order.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:  # OSQP (and scipy.sparse) load when an OSQP problem is set up: DAQP needs none
    import scipy.sparse as sp

from hilbench.errors import SolverError
from hilbench.scenario.model import DaqpConfig, OsqpConfig

__all__ = ["DaqpQp", "DenseQp", "QpResult", "QpSolver"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


class QpSolver(Protocol):
    """A dense QP backend: set up once for a shape, then ``solve`` with new values."""

    def solve(
        self,
        p: FloatArray,
        q: FloatArray,
        a: FloatArray,
        lo: FloatArray,
        hi: FloatArray,
        x0: FloatArray | None = None,
    ) -> QpResult: ...


@dataclass(frozen=True, slots=True)
class QpResult:
    x: FloatArray | None
    status: str
    ok: bool
    iterations: int


def _pattern(mask: BoolArray) -> tuple[sp.csc_matrix, npt.NDArray[np.intp], npt.NDArray[np.intp]]:
    import scipy.sparse as sp

    m = sp.csc_matrix(mask.astype(np.float64))
    m.sort_indices()
    cols = np.repeat(np.arange(mask.shape[1]), np.diff(m.indptr))
    return m, m.indices.astype(np.intp), cols.astype(np.intp)


class DenseQp:
    """min 1/2 z'Pz + q'z  s.t.  l <= A z <= u, with fixed patterns ``p_mask`` and ``a_mask``."""

    def __init__(self, p_mask: BoolArray, a_mask: BoolArray, settings: OsqpConfig) -> None:
        import osqp

        st = osqp.SolverStatus
        self._ok = {int(st.OSQP_SOLVED), int(st.OSQP_SOLVED_INACCURATE)}
        n = p_mask.shape[0]
        if p_mask.shape != (n, n) or a_mask.shape[1] != n:
            raise SolverError(f"QP shape mismatch: P {p_mask.shape}, A {a_mask.shape}")
        self.n, self.m = n, a_mask.shape[0]
        pm, pr, pc = _pattern(np.triu(p_mask))
        am, ar, ac = _pattern(a_mask)
        # flat (C-order) positions of the patterns' values in CSC order: one np.take per
        # matrix instead of a two-index gather
        self._pflat = pr * n + pc
        self._aflat = ar * n + ac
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
        px = np.take(p, self._pflat)
        ax = np.take(a, self._aflat)
        self._solver.update(q=q, l=lo, u=hi, Px=px, Ax=ax)
        if x0 is not None:
            self._solver.warm_start(x=x0)
        res = self._solver.solve(raise_error=False)
        ok = (
            res.info.status_val in self._ok
            and res.x is not None
            and bool(np.all(np.isfinite(res.x)))
        )
        return QpResult(
            x=np.asarray(res.x) if ok else None,
            status=str(res.info.status),
            ok=ok,
            iterations=int(res.info.iter),
        )


_DAQP_INF = 1e30  # DAQP's infinity
_DAQP_ITER_LIMIT = -4  # DAQP's exit flag when the iteration limit ends the solve


class DaqpQp:
    """The same dense QP solved by DAQP (a dual active-set solver for small dense QPs).

    The default backend (``controller.solver: daqp``): exact active-set solutions, bounded by
    ``controller.daqp.iter_limit`` active-set iterations.  One ``daqp.Model`` workspace per
    problem shape, set up on the first solve; later solves update its data and start from the
    previous step's active set (DAQP's warm start: the same solution to rounding, in fewer
    iterations; the counts measured are in docs/benchmarks.md).
    After a failed solve the next one starts cold.
    """

    def __init__(self, p_mask: BoolArray, a_mask: BoolArray, settings: DaqpConfig) -> None:
        try:
            import daqp
        except ImportError as exc:
            raise SolverError(
                "controller.solver: daqp is not installed (bash scripts/setup.sh, or "
                "pip install daqp); controller.solver: osqp needs no extra package"
            ) from exc
        self._iter_limit = settings.iter_limit
        self._daqp = daqp
        self.n, self.m = p_mask.shape[0], a_mask.shape[0]
        self._model: Any = None
        self._cold = np.zeros(self.m, dtype=np.int32)
        self._warm = False
        self._bu = np.empty(self.m)
        self._bl = np.empty(self.m)

    def solve(
        self,
        p: FloatArray,
        q: FloatArray,
        a: FloatArray,
        lo: FloatArray,
        hi: FloatArray,
        x0: FloatArray | None = None,
    ) -> QpResult:
        """Solve with the values given; ``x0`` is ignored (the warm start is the active set)."""
        bu = np.minimum(hi, _DAQP_INF, out=self._bu)
        bl = np.maximum(lo, -_DAQP_INF, out=self._bl)
        p = np.ascontiguousarray(p)
        q = np.ascontiguousarray(q)
        a = np.ascontiguousarray(a)
        model = self._model
        if model is None:
            model = self._model = self._daqp.Model()
            model.settings = {"iter_limit": self._iter_limit}  # a setter: the getter copies
            model.setup(p, q, a, bu, bl, self._cold)
        elif self._warm:
            model.update(H=p, f=q, A=a, bupper=bu, blower=bl)
        else:
            model.update(H=p, f=q, A=a, bupper=bu, blower=bl, sense=self._cold)
        x, _, flag, info = model.solve()
        ok = flag > 0 and bool(np.isfinite(x).all())
        self._warm = ok
        iters = int(info.get("iterations", 0)) if isinstance(info, dict) else 0
        if ok:
            status = "solved"
        elif flag == -1:
            status = "primal infeasible"
        elif flag == _DAQP_ITER_LIMIT:
            status = "maximum iterations reached"
        else:
            status = f"daqp exit {flag}"
        return QpResult(
            x=np.asarray(x, dtype=np.float64) if ok else None,
            status=status,
            ok=ok,
            iterations=iters,
        )
