"""The ``virtual`` interface: an in-process CAN bus with python-can's ``BusABC`` API.

Every :class:`InProcessBus` opened on the same ``channel`` name in one process sees the frames
the others send -- what python-can's ``VirtualBus`` does, with three differences that matter to
a bench of four nodes in threads of one interpreter (docs/bench-bus.md has the figures):

* **one copy per frame, not per receiver.**  ``VirtualBus`` deep-copies every frame for every
  receiver (``copy.deepcopy`` of a ``can.Message``, the dearest part of a send).  Here
  ``send`` makes one copy (the sender may reuse its object) and every receiver gets that
  copy: a received frame is read-only by contract, as a frame read from a socket buffer
  would be for a real node.
  The bench nodes only read received frames (the gateway forwards a new ``can.Message``).
* **filters apply at delivery**, as the kernel applies SocketCAN filters: a frame goes into a
  receiver's queue only if it passes that receiver's ``set_filters`` (``VirtualBus`` queues
  every frame and filters in ``recv``), so a node is not woken -- and does not compete for the
  GIL -- for frames it ignores.  Exact-ID filters (mask covering every ID bit) are matched by
  set lookup; any other filter by python-can's own rule.
* **one total order**: a send distributes under the channel's lock, so two threads sending at
  once reach every receiver in the same order (the lockstep log relies on one total order).

A bus can instead be a **tap** (:meth:`InProcessBus.set_tap`): the frames it accepts are
handed to a callback in the sender's thread, under the channel's lock, in the one total order,
instead of being queued.  The bench's recorder logs the ``virtual`` bus so: a fourth thread
woken for each of ~16 frames a period cost a fifth of a lockstep run (docs/bench-bus.md).

Stamps are the send time (``time.time()``), as on ``VirtualBus``; ``channel`` of a received
frame is the channel name, ``is_rx`` is True (False on the sender's own echo, with
``receive_own_messages=True``).  Receive queues are unbounded ``queue.SimpleQueue`` objects
(as ``VirtualBus`` with ``rx_queue_size=0``).
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable
from typing import Any

import can
from can.bus import CanProtocol
from can.typechecking import CanFilters

__all__ = ["InProcessBus", "exact_ids"]

_STD_MASK = 0x7FF
_EXT_MASK = 0x1FFFFFFF

# channel name -> the buses open on it (replaced, never mutated, under _LOCK: senders iterate
# a snapshot)
_CHANNELS: dict[str, tuple[InProcessBus, ...]] = {}
_CHANNEL_LOCKS: dict[str, threading.Lock] = {}
_LOCK = threading.Lock()


def exact_ids(filters: CanFilters) -> frozenset[tuple[int, bool]] | None:
    """The (id, extended) set the filters accept, or None if one of them is not exact-ID."""
    ids: set[tuple[int, bool]] = set()
    for f in filters:
        ext = f.get("extended")
        if ext is None:
            return None
        full = _EXT_MASK if ext else _STD_MASK
        if f["can_mask"] & full != full:
            return None
        ids.add((f["can_id"] & full, bool(ext)))
    return frozenset(ids)


class InProcessBus(can.BusABC):
    """A bus on in-process channel ``channel`` (any string; one channel per name).

    ``receive_own_messages`` echoes sent frames to this bus too; ``protocol`` is what
    ``bus.protocol`` reports (CAN FD by default: the bench's target angles are CAN FD frames).
    Further keyword arguments go to ``can.BusABC`` (e.g. ``can_filters``).
    """

    def __init__(
        self,
        channel: str = "channel-0",
        *,
        receive_own_messages: bool = False,
        protocol: CanProtocol = CanProtocol.CAN_FD,
        **kwargs: Any,
    ) -> None:
        self._ids: frozenset[tuple[int, bool]] | None = None
        self._general = False  # filters set that are not all exact-ID: python-can's matching
        self._queue: queue.SimpleQueue[can.Message] = queue.SimpleQueue()
        self._tap: Callable[[can.Message], None] | None = None
        super().__init__(channel=channel, **kwargs)
        self.channel_id = channel
        self.channel_info = f"hilbench in-process bus channel {channel}"
        self.receive_own_messages = receive_own_messages
        self._can_protocol = protocol
        self._open = True
        with _LOCK:
            self._peers_lock = _CHANNEL_LOCKS.setdefault(channel, threading.Lock())
            _CHANNELS[channel] = (*_CHANNELS.get(channel, ()), self)

    # -- filters (applied when a frame is delivered) -------------------------------------------
    def _apply_filters(self, filters: CanFilters | None) -> None:
        if not filters:
            self._ids, self._general = None, False
            return
        self._ids = exact_ids(filters)
        self._general = self._ids is None

    def _accepts(self, msg: can.Message) -> bool:
        if self._ids is not None:
            return (msg.arbitration_id, msg.is_extended_id) in self._ids
        return not self._general or self._matches_filters(msg)

    def set_tap(self, tap: Callable[[can.Message], None] | None) -> None:
        """Hand accepted frames to ``tap`` (in the sender's thread, under the channel lock)
        instead of queueing them; None queues again.  ``tap`` must not send on this channel
        (the lock is not reentrant) and must not raise: an exception reaches the sender."""
        self._tap = tap

    # -- send / receive --------------------------------------------------------------------------
    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        """Deliver ``msg`` (one copy, stamped now) to every other bus on the channel whose
        filters accept it; ``timeout`` is ignored (the queues are unbounded)."""
        if not self._open:
            raise can.CanOperationError("Cannot operate on a closed bus")
        stamp = time.time()
        rx = _copy(msg, stamp, self.channel_id, is_rx=True)
        with self._peers_lock:
            for bus in _CHANNELS.get(self.channel_id, ()):
                if bus is self:
                    if self.receive_own_messages and bus._accepts(rx):
                        bus._queue.put(_copy(msg, stamp, self.channel_id, is_rx=False))
                elif bus._accepts(rx):
                    if bus._tap is None:
                        bus._queue.put(rx)
                    else:
                        bus._tap(rx)

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        if not self._open:
            raise can.CanOperationError("Cannot operate on a closed bus")
        try:
            if timeout is not None and timeout <= 0:
                return self._queue.get_nowait(), True
            return self._queue.get(timeout=timeout), True
        except queue.Empty:
            return None, True

    def shutdown(self) -> None:
        super().shutdown()
        if not self._open:
            return
        self._open = False
        with _LOCK:
            rest = tuple(b for b in _CHANNELS.get(self.channel_id, ()) if b is not self)
            if rest:
                _CHANNELS[self.channel_id] = rest
            else:
                _CHANNELS.pop(self.channel_id, None)
                _CHANNEL_LOCKS.pop(self.channel_id, None)


def _copy(msg: can.Message, stamp: float, channel: str, *, is_rx: bool) -> can.Message:
    return can.Message(
        timestamp=stamp,
        arbitration_id=msg.arbitration_id,
        is_extended_id=msg.is_extended_id,
        is_remote_frame=msg.is_remote_frame,
        is_error_frame=msg.is_error_frame,
        channel=channel,
        dlc=msg.dlc,
        data=bytes(msg.data),  # a bytearray would be shared, not copied
        is_fd=msg.is_fd,
        is_rx=is_rx,
        bitrate_switch=msg.bitrate_switch,
        error_state_indicator=msg.error_state_indicator,
        check=False,
    )
