"""Periodic restbus traffic: the ``kind: dbc`` and ``kind: load`` sources (docs/network.md,
"Restbus").

Each message is sent at ``phase + k * period`` (k = 0, 1, ...; computed from k, never summed,
so an hour-long run does not drift); the frames of one source come out in time order, ties in
the order of the messages (deterministic).
"""

from __future__ import annotations

import heapq
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

from hilbench.network.types import WireFrame

__all__ = ["PeriodicMessage", "PeriodicSource"]


@dataclass(frozen=True, slots=True)
class PeriodicMessage:
    """One cyclic message: its frame (``t_queued`` ignored), period and phase, s."""

    frame: WireFrame
    period_s: float
    phase_s: float


class PeriodicSource:
    """A :class:`~hilbench.network.types.RestbusSource` of cyclic messages.

    ``load`` is the share of the bus the source takes in the long run (each message's wire
    time over its period, summed), at the bit rates it was built for.
    """

    def __init__(self, name: str, messages: Sequence[PeriodicMessage], load: float) -> None:
        if not messages:
            raise ValueError("a periodic source needs at least one message")
        self.name = name
        self.messages = tuple(messages)
        self.load = load
        # (next time, message index, k): the heap's order is time, then message order
        self._heap = [(m.phase_s, i, 0) for i, m in enumerate(self.messages)]
        heapq.heapify(self._heap)

    def timed_until(self, t_end: float) -> Iterator[tuple[float, WireFrame]]:
        """What :meth:`frames_until` yields, as (t_queued, the message's own frame): the
        frame is the message's template (its ``t_queued`` ignored), not a copy (for
        :meth:`~hilbench.network.medium.BusMedium.submit_quiet`)."""
        heap, msgs = self._heap, self.messages
        while heap and heap[0][0] <= t_end:
            t, i, k = heap[0]
            m = msgs[i]
            heapq.heapreplace(heap, (m.phase_s + (k + 1) * m.period_s, i, k + 1))
            yield t, m.frame

    def frames_until(self, t_end: float) -> Iterator[WireFrame]:
        """Every frame not yet yielded whose ``t_queued <= t_end``, in time order."""
        heap, msgs = self._heap, self.messages
        while heap and heap[0][0] <= t_end:
            t, i, k = heap[0]
            m = msgs[i]
            heapq.heapreplace(heap, (m.phase_s + (k + 1) * m.period_s, i, k + 1))
            f = m.frame  # the constructor, not dataclasses.replace: 3x faster per frame
            yield WireFrame(
                t,
                f.sender,
                f.arbitration_id,
                f.data,
                f.is_extended,
                f.is_remote,
                f.is_fd,
                f.brs,
                f.dlc,
                f.tag,
            )
