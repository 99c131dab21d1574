"""Realtime scheduling of this process: SCHED_FIFO and timer slack (Linux), standard library
only (the stall probe and the tuned node processes use it; docs/bench.md)."""

from __future__ import annotations

import ctypes
import os

__all__ = ["set_timer_slack", "take_fifo"]

_PR_SET_TIMERSLACK = 29


def set_timer_slack(ns: int) -> bool:
    """prctl(PR_SET_TIMERSLACK, ns) for this thread (Linux); False where unavailable."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return int(libc.prctl(_PR_SET_TIMERSLACK, ctypes.c_ulong(ns), 0, 0, 0)) == 0
    except (OSError, AttributeError):
        return False


def take_fifo(priority: int) -> tuple[str, str | None]:
    """Make this process SCHED_FIFO at ``priority``: (``"SCHED_FIFO <p>"``, None), or
    (``"SCHED_OTHER"``, why the kernel refused) where it does not permit it."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (OSError, AttributeError) as exc:
        return "SCHED_OTHER", str(exc)
    return f"SCHED_FIFO {priority}", None
