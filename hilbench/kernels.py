"""Compiled kernels: numba where it is installed (the ``fast`` extra), readable Python otherwise.

The inner loops a profile singled out (the plant's RK4 step, the controller's condensed
prediction and QP build; docs/benchmarks.md "Session 6") have a compiled form next to their
readable reference.  Which one runs is decided once per process:

* ``HILBENCH_KERNELS=auto`` (default): compiled when numba imports, reference otherwise;
* ``HILBENCH_KERNELS=python``: always the reference (a pure-Python install behaves like this);
* ``HILBENCH_KERNELS=numba``: compiled, and an error when numba is missing
  (hilbench.settings reads the variable; docs/settings.md).

The plant kernel is the same floating-point operations in the same order as the reference
(bit-identical states; tests/vehicle/test_plant_kernel.py).  The controller kernel evaluates
the same formulas with loops instead of BLAS calls, so its QP data agree with the reference to
rounding (relative 1e-12; tests/control/test_step_kernel.py) and a run's commands agree to the
CAN frame's resolution; byte-identical logs hold for one installation (same kernels), which
``metrics.json`` records as ``kernels``.  Compiled code is cached next to the modules
(numba ``cache=True``), so only the first process of an installation pays the compile time.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

from hilbench.errors import ConfigError
from hilbench.settings import settings

__all__ = ["ENV", "enabled", "kind", "njit"]

ENV = "HILBENCH_KERNELS"
F = TypeVar("F", bound=Callable[..., Any])

_choice = settings().kernels  # a bad value: the one ConfigError line naming HILBENCH_KERNELS

_numba: Any = None
if _choice != "python":
    try:
        import numba as _numba
    except ImportError as exc:
        if _choice == "numba":
            raise ConfigError(
                f"{ENV}=numba but numba is not installed (pip install 'hilbench[fast]')"
            ) from exc
        _numba = None


def enabled() -> bool:
    """True when the compiled kernels run in this process."""
    return _numba is not None


def kind() -> str:
    """``numba <version>`` or ``python``: what ran (recorded in metrics.json)."""
    return f"numba {_numba.__version__}" if _numba is not None else "python"


def njit(fn: F) -> F:
    """``numba.njit(cache=True)`` when the kernels are enabled; the function itself otherwise
    (then it is plain Python, slower but the same arithmetic)."""
    if _numba is None:
        return fn
    return _numba.njit(cache=True)(fn)  # type: ignore[no-any-return]
