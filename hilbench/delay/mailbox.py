"""The SBW node's single-buffer receive mailbox, sampled only at cycle starts (P Fig. 2).

Frames are *offered* with the time they reached the node; a *latch* at a cycle start s takes
every pending frame with arrival <= s + 1 ns (at-or-after rule: a frame arriving exactly at a
start takes effect at that start; one arriving mid-cycle waits for the next start), in order of
arrival (ties in offer order), and applies the mailbox rule:

* ``newest-arrival`` (default, a real single-buffer mailbox): each frame overwrites the
  previous one, so the last to arrive wins, even when it is older (overtaking);
* ``newest-seq``: the highest sequence number wins, also against the command already applied:
  a frame older than (or equal to) the applied one is rejected.

The mailbox keeps its content across cycles: a latch with nothing new applies the previous
command again (``fresh=False``).  Frames taken at a latch and not applied are listed in
``Latch.overwritten`` (in arrival order), rejected ones included.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from hilbench.delay.clock import TIME_TOL_S
from hilbench.delay.types import Command, Latch
from hilbench.errors import ConfigError, NodeError

__all__ = ["MailboxPolicy", "SbwMailbox"]

MailboxPolicy = Literal["newest-arrival", "newest-seq"]


@dataclass(frozen=True, slots=True)
class _Pending:
    arrived_s: float
    order: int
    cmd: Command


class SbwMailbox:
    """The SBW mailbox (see the module docstring for the rule).

    Counters: ``applied_count`` (latches that applied a new frame), ``overwritten_count``
    (frames never applied), ``late_count`` (frames offered with an arrival time before the
    previous latch: they are taken at the next one, as if they had arrived just after it).
    """

    def __init__(self, policy: MailboxPolicy = "newest-arrival") -> None:
        if policy not in ("newest-arrival", "newest-seq"):
            raise ConfigError(
                f"sbw.policy: expected 'newest-arrival' or 'newest-seq', got {policy!r}"
            )
        self.policy: MailboxPolicy = policy
        self._pending: list[_Pending] = []
        self._offers = 0
        self._current: Command | None = None
        self._current_arrived: float | None = None
        self._last_latch = -math.inf
        self.applied_count = 0
        self.overwritten_count = 0
        self.late_count = 0

    @property
    def current(self) -> Command | None:
        """The command applied at the latest latch (None before any)."""
        return self._current

    @property
    def pending(self) -> int:
        """Frames offered and not yet taken by a latch."""
        return len(self._pending)

    def offer(self, cmd: Command, arrived_s: float) -> None:
        """A frame reached the mailbox at ``arrived_s`` (offers may come in any time order)."""
        if not math.isfinite(arrived_s):
            raise NodeError(f"mailbox: arrival time of seq {cmd.seq} is not finite")
        if arrived_s < self._last_latch - TIME_TOL_S:
            self.late_count += 1
        self._pending.append(_Pending(arrived_s, self._offers, cmd))
        self._offers += 1

    def latch(self, at_s: float) -> Latch:
        """Sample the mailbox at the cycle start ``at_s`` (latch times must not decrease)."""
        if at_s < self._last_latch - TIME_TOL_S:
            raise NodeError(f"mailbox: latch at {at_s} s after a latch at {self._last_latch} s")
        self._last_latch = max(self._last_latch, at_s)
        cutoff = at_s + TIME_TOL_S
        taken = sorted(
            (p for p in self._pending if p.arrived_s <= cutoff),
            key=lambda p: (p.arrived_s, p.order),
        )
        self._pending = [p for p in self._pending if p.arrived_s > cutoff]
        winner = self._choose(taken)
        fresh = winner is not None
        if winner is not None:
            self._current, self._current_arrived = winner.cmd, winner.arrived_s
            self.applied_count += 1
        lost = tuple(p.cmd for p in taken if p is not winner)
        self.overwritten_count += len(lost)
        return Latch(
            at_s=at_s,
            applied=self._current,
            arrived_s=self._current_arrived,
            fresh=fresh,
            overwritten=lost,
        )

    def _choose(self, taken: list[_Pending]) -> _Pending | None:
        """The frame the rule applies among ``taken`` (arrival order), or None to keep."""
        if not taken:
            return None
        if self.policy == "newest-arrival":
            return taken[-1]
        best = taken[0]
        for p in taken[1:]:
            if p.cmd.seq >= best.cmd.seq:  # equal seq: the later arrival, as a buffer would
                best = p
        if self._current is not None and best.cmd.seq <= self._current.seq:
            return None
        return best
