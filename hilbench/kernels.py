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
numba itself is imported at the first kernel call, not when the kernels are defined: the
gateway and recorder nodes, the launcher and the CLI commands that run no controller never
import it (an import of ~1.7 s of CPU here, ~20 s in the emulated VM guest, docs/vcan-vm.md).

The cache is keyed by the CPU it was compiled for (numba's own rule): a tree that several
CPUs share (a VM guest over 9p, as the VM tier runs, a container built elsewhere) compiles
again on each unless both sides set ``NUMBA_CPU_NAME=generic`` (numba's variable; the VM
tier does, docs/vcan-vm.md "Compiled kernels"); generic code measured 16 % slower here
(``scripts/bench_generic_cpu.py``), so it is not the default.
"""

from __future__ import annotations

import functools
import importlib.metadata
import importlib.util
import sys
from collections.abc import Callable
from typing import Any, TypeVar

from hilbench.errors import ConfigError
from hilbench.settings import settings

__all__ = ["ENV", "enabled", "kind", "njit"]

ENV = "HILBENCH_KERNELS"
F = TypeVar("F", bound=Callable[..., Any])

_choice = settings().kernels  # a bad value: the one ConfigError line naming HILBENCH_KERNELS

_loaded: dict[str, Any] = {}
"""``{"numba": the module}`` once the first kernel call imported it."""
#: numba is importable here (found without importing it; decided once per process)
_available = False
if _choice != "python":
    _available = importlib.util.find_spec("numba") is not None
    if not _available and _choice == "numba":
        raise ConfigError(f"{ENV}=numba but numba is not installed (pip install 'hilbench[fast]')")

#: every kernel defined so far: (module name, function name, the Python function)
_KERNELS: list[tuple[str, str, Callable[..., Any]]] = []


def _activate() -> Any:
    """Import numba (once) and put a compiled dispatcher in place of every kernel defined so
    far, in its module's namespace, so a kernel that calls another finds the compiled one
    (numba resolves globals when it compiles).  Called by the first kernel call."""
    if "numba" not in _loaded:
        import numba

        _loaded["numba"] = numba
        for module, name, fn in _KERNELS:
            setattr(sys.modules[module], name, numba.njit(cache=True)(fn))
    return _loaded["numba"]


def enabled() -> bool:
    """True when the compiled kernels run in this process (numba is imported at the first
    kernel call, not here: a process that never runs one never pays its import)."""
    return _available


def kind() -> str:
    """``numba <version>`` or ``python``: what ran (recorded in metrics.json)."""
    return f"numba {importlib.metadata.version('numba')}" if _available else "python"


def njit(fn: F) -> F:
    """``numba.njit(cache=True)`` when the kernels are enabled; the function itself otherwise
    (then it is plain Python, slower but the same arithmetic).

    The compiled form is made at the first call of any kernel (:func:`_activate`): until then
    the module holds a forwarding function, afterwards the dispatcher itself, so callers
    that look the kernel up in its module (``step_kernel.build_qp_into``) call numba
    directly; a reference taken earlier (``from m import k``) forwards, at ~0.3 us a call."""
    if not _available:
        return fn
    if "numba" in _loaded:  # numba is loaded already: compile lazily as numba does
        return _loaded["numba"].njit(cache=True)(fn)  # type: ignore[no-any-return]
    _KERNELS.append((fn.__module__, fn.__name__, fn))
    module, name = fn.__module__, fn.__name__

    @functools.wraps(fn)
    def first_call(*args: Any) -> Any:
        _activate()
        return getattr(sys.modules[module], name)(*args)

    return first_call  # type: ignore[return-value]
