"""CPU affinity of a lockstep run: the clocked nodes share one CPU.

A lockstep period is one node's turn at a time, so one CPU costs no parallelism, and sharing
it pays twice:

* **one order of delivery** on the process buses: a kernel queues a looped-back frame (vcan,
  and UDP on ``lo``) on the sending CPU's backlog and drains each CPU's backlog on its own, so
  frames sent from two CPUs have no promised order; with every clocked node on one CPU there
  is one backlog and one order for every reader, as on a real CAN bus (docs/bench.md);
* **no cross-CPU wake-ups** on ``virtual``, where the nodes are threads of one process that
  hand the turn to each other: waking a thread on another, idle, CPU is dear, and it happens
  about ten times per period (the figures: docs/bench-bus.md).

The pinned node processes also run under ``SCHED_BATCH``: a woken batch task does not preempt
the running one, so the plant sends its seven frames of a sample before the VCU, woken by the
first, gets the CPU and reads them all (instead of one context switch per frame). The order
of the frames is the protocol's either way; measured: udp-netns run phase 0.63 -> 0.58 s for
the paper's scenario, alternating runs (docs/benchmarks.md, "Session 8").

``HILBENCH_LOCKSTEP_CPU`` (hilbench.settings, docs/settings.md): ``auto`` (default, the lowest
CPU this process may use), a CPU number, or ``off``.
"""

from __future__ import annotations

import contextlib
import os

from hilbench.errors import ConfigError
from hilbench.settings import settings

__all__ = ["LOCKSTEP_CPU_ENV", "lockstep_cpu", "pin_lockstep", "pin_this_thread"]

LOCKSTEP_CPU_ENV = "HILBENCH_LOCKSTEP_CPU"
"""Environment variable: the CPU the clocked nodes of a lockstep run share (default: the lowest
CPU this process may use), or ``off`` to leave them unpinned."""


def lockstep_cpu() -> int | None:
    """The CPU a lockstep run's nodes share, or None (``off``, or no affinity support)."""
    want = settings().lockstep_cpu
    if want == "off" or not hasattr(os, "sched_setaffinity"):
        return None
    try:
        allowed = os.sched_getaffinity(0)
    except OSError as exc:
        raise ConfigError(f"{LOCKSTEP_CPU_ENV}: cannot read this process's CPUs ({exc})") from exc
    cpu = min(allowed) if want == "auto" else want
    if cpu not in allowed:
        raise ConfigError(
            f"{LOCKSTEP_CPU_ENV}={str(want)!r}: expected 'auto', 'off' or a CPU this process "
            f"may use (allowed: {sorted(allowed)})"
        )
    assert isinstance(cpu, int)
    return cpu


def pin_lockstep(role: str) -> int | None:
    """Pin this node process of a lockstep run (not the recorder) to the shared CPU; the CPU,
    or None when not pinned."""
    if role == "recorder":
        return None
    cpu = lockstep_cpu()
    if cpu is None:
        return None
    try:
        os.sched_setaffinity(0, {cpu})
    except OSError as exc:
        raise ConfigError(f"{LOCKSTEP_CPU_ENV}: cannot pin to CPU {cpu} ({exc})") from exc
    if hasattr(os, "SCHED_BATCH"):  # best effort: Linux, any user
        with contextlib.suppress(OSError):
            os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))
    return cpu


def pin_this_thread(cpu: int | None) -> None:
    """Pin the calling thread (Linux affinity is per thread) to ``cpu``; None: leave it."""
    if cpu is not None:
        with contextlib.suppress(OSError):
            os.sched_setaffinity(0, {cpu})
