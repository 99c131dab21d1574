"""The ``HILBENCH_*`` environment variables, read in one place (docs/settings.md).

A scenario configures a run; these variables only tune how the host runs it (realtime
tuning, profiling, CPU affinity, which kernels, input bounds) and never change its outputs'
meaning.  :func:`settings` reads them into one frozen :class:`Settings`; a bad value is one
:class:`~hilbench.errors.ConfigError` line naming the variable and what it expects.
``hilbench run`` and ``hilbench sim`` echo the effective values into ``settings.json``.

Light at import time (standard library and ``hilbench.errors`` only): ``hilbench.kernels``
reads it while being imported, and the CLI modules use it.
"""

from __future__ import annotations

import functools
import json
import os
from dataclasses import asdict, dataclass
from pathlib import Path

from hilbench.errors import ConfigError, InputError

__all__ = ["BOUNDS", "VARIABLES", "Settings", "settings", "write_settings"]

#: The input bounds (hilbench.limits): variable -> default.
BOUNDS: dict[str, int] = {
    "HILBENCH_MAX_PERIODS": 3_600_000,
    "HILBENCH_MAX_RUNS": 10_000,
    "HILBENCH_MAX_FILE_MB": 16,
    "HILBENCH_MAX_DBC_MB": 8,
    "HILBENCH_MAX_LOG_MB": 2048,
}

#: Every variable :func:`settings` reads.
VARIABLES: tuple[str, ...] = (
    "HILBENCH_RT",
    "HILBENCH_RT_SPIN_US",
    "HILBENCH_PROFILE",
    "HILBENCH_PROFILE_CLOCK",
    "HILBENCH_LOCKSTEP_CPU",
    "HILBENCH_KERNELS",
    *BOUNDS,
)


@dataclass(frozen=True)
class Settings:
    """The effective value of every ``HILBENCH_*`` variable (docs/settings.md)."""

    rt: str = "auto"
    """HILBENCH_RT: ``auto`` tunes the node processes of a realtime run, ``off`` does not."""
    rt_spin_us: float = 1000.0
    """HILBENCH_RT_SPIN_US: the hybrid wait's polling window before a deadline, us."""
    profile: str | None = None
    """HILBENCH_PROFILE: a directory (relative: in the run directory) for per-node profiles."""
    profile_clock: str = "wall"
    """HILBENCH_PROFILE_CLOCK: ``wall`` or ``cpu`` (the process CPU clock) for the profiles."""
    lockstep_cpu: int | str = "auto"
    """HILBENCH_LOCKSTEP_CPU: ``auto``, ``off`` or a CPU number (hilbench.nodes.affinity)."""
    kernels: str = "auto"
    """HILBENCH_KERNELS: ``auto``, ``python`` or ``numba`` (hilbench.kernels)."""
    max_periods: int = BOUNDS["HILBENCH_MAX_PERIODS"]
    max_runs: int = BOUNDS["HILBENCH_MAX_RUNS"]
    max_file_mb: int = BOUNDS["HILBENCH_MAX_FILE_MB"]
    max_dbc_mb: int = BOUNDS["HILBENCH_MAX_DBC_MB"]
    max_log_mb: int = BOUNDS["HILBENCH_MAX_LOG_MB"]

    def bound(self, env: str) -> int:
        """The value of the bound whose variable is ``env`` (``HILBENCH_MAX_RUNS``, ...)."""
        value: int = getattr(self, env.removeprefix("HILBENCH_").lower())
        return value

    def as_dict(self) -> dict[str, object]:
        """Variable name -> effective value (``settings.json``)."""
        return {f"HILBENCH_{k.upper()}": v for k, v in asdict(self).items()}


def _choice(name: str, raw: str | None, choices: tuple[str, ...]) -> str:
    value = (raw or "").strip().lower() or choices[0]
    if value not in choices:
        raise ConfigError(f"{name}: expected {', '.join(choices)}, got {value!r}")
    return value


def _spin_us(raw: str | None) -> float:
    if raw is None:
        return 1000.0
    try:
        return float(raw)
    except ValueError:
        raise ConfigError(f"HILBENCH_RT_SPIN_US: expected microseconds, got {raw!r}") from None


def _lockstep_cpu(raw: str | None) -> int | str:
    want = (raw or "auto").strip().lower() or "auto"
    if want in ("auto", "off"):
        return want
    try:
        return int(want)
    except ValueError:
        raise ConfigError(
            f"HILBENCH_LOCKSTEP_CPU={want!r}: expected 'auto', 'off' or a CPU this process may use"
        ) from None


def _bound(name: str, raw: str | None) -> int:
    if raw is None or not raw.strip():
        return BOUNDS[name]
    try:
        v = int(raw)
    except ValueError:
        raise InputError(f"{name}: expected a whole number, got {raw!r}") from None
    if v < 1:
        raise InputError(f"{name}: expected a number >= 1, got {v}")
    return v


@functools.lru_cache(maxsize=8)
def _parse(raw: tuple[str | None, ...]) -> Settings:
    env = dict(zip(VARIABLES, raw, strict=True))
    return Settings(
        rt=_choice("HILBENCH_RT", env["HILBENCH_RT"], ("auto", "off")),
        rt_spin_us=_spin_us(env["HILBENCH_RT_SPIN_US"]),
        profile=env["HILBENCH_PROFILE"] or None,
        profile_clock=_choice(
            "HILBENCH_PROFILE_CLOCK", env["HILBENCH_PROFILE_CLOCK"], ("wall", "cpu")
        ),
        lockstep_cpu=_lockstep_cpu(env["HILBENCH_LOCKSTEP_CPU"]),
        kernels=_choice("HILBENCH_KERNELS", env["HILBENCH_KERNELS"], ("auto", "python", "numba")),
        **{n.removeprefix("HILBENCH_").lower(): _bound(n, env[n]) for n in BOUNDS},
    )


def settings() -> Settings:
    """The settings of the current environment (parsed once per distinct environment)."""
    return _parse(tuple(os.environ.get(name) for name in VARIABLES))


def write_settings(out_dir: Path) -> Path:
    """Echo the effective settings into ``out_dir/settings.json``; its path."""
    path = out_dir / "settings.json"
    path.write_text(json.dumps(settings().as_dict(), sort_keys=True, indent=2) + "\n", "utf-8")
    return path
