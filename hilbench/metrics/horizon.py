"""The horizons a run used: mean and max prediction horizon Np, mean control horizon Nc.

One definition for both sources: the in-process simulation keeps the per-period values in
memory (``SimResult.horizon``), a bench run's trace.csv has them as columns
(:func:`hilbench.experiments.tasks.horizon_stats`); tune's ``--time np`` reads either.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

__all__ = ["horizon_summary"]


def horizon_summary(nps: Sequence[float], ncs: Sequence[float]) -> dict[str, float]:
    """``np_mean``, ``np_max`` and ``nc_mean`` in periods (NaN when no period had them),
    summed in period order (so the numbers are the same from memory and from the trace)."""
    if not nps:
        return {"np_mean": math.nan, "np_max": math.nan, "nc_mean": math.nan}
    return {
        "np_mean": sum(nps) / len(nps),
        "np_max": max(nps),
        "nc_mean": sum(ncs) / len(ncs) if ncs else math.nan,
    }
