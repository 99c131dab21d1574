"""The CAN bus as a shared medium in bench time: queueing, arbitration, wire time, bit errors.

Pure and deterministic (docs/network.md).  Each sender has one FIFO transmit queue; whenever the
bus is idle, the queue heads that are ready compete and the lowest arbitration field wins
(non-preemptive: a frame on the wire finishes).  A frame reaches its receivers at the end of
its EOF; the intermission then keeps the bus busy before the next SOF can start.  Latency =
queueing + arbitration wait + wire time.

With a bit error rate p a transmission of n bits is hit with probability 1 - (1 - p)^n; the
first errored bit is drawn (truncated geometric), the frame is destroyed by an error frame
from the bit after it, and the sender retransmits (it arbitrates again).  Transmit and receive
error counters follow ISO 11898-1 (error active / passive / bus-off).

The caller drives time: :meth:`BusMedium.submit` frames (never earlier than :attr:`now`) and
pull :meth:`BusMedium.next_delivery` up to a time; the medium stops at each delivery so that
the caller can react (a gateway queues its forward) before the bus decides anything later.
Arbitration at an instant ``s`` is decided only once the caller has advanced past ``s``, so a
frame queued exactly at an idle instant takes part in that arbitration.
"""

from __future__ import annotations

import heapq
import math
from collections import deque
from collections.abc import Callable, Iterable

import numpy as np

from hilbench.network.framelen import (
    INTERMISSION_BITS,
    PASSIVE_SUSPEND_BITS,
    error_frame_bits,
    wire_bits,
)
from hilbench.network.latency import LatencyHistogram
from hilbench.network.types import Delivery, MediumCounters, WireFrame, arbitration_key

__all__ = [
    "BUS_OFF_RECOVERY_BITS",
    "DEFAULT_WINDOW_S",
    "BusMedium",
    "Delivery",
    "MediumCounters",
    "arbitration_key",
]

#: Bus-off recovery: 128 occurrences of 11 consecutive recessive bits (ISO 11898-1), taken as
#: 128 x 11 nominal bit times after bus-off (exact on an idle bus; docs/network.md).
BUS_OFF_RECOVERY_BITS = 128 * 11
#: Bus load is measured over fixed windows of this length (s).
DEFAULT_WINDOW_S = 0.1
#: Frames one sender's queue holds; a frame offered to a full queue is dropped (counted).
DEFAULT_MAX_QUEUE = 4096

_ERROR_PASSIVE = 128  # a counter above 127
_BUS_OFF = 256  # TEC above 255
# Fixed bits after an FD frame's CRC delimiter (ACK slot, ACK delimiter, EOF, intermission)
_FD_TAIL = 12


_Info = tuple[int, float, float, int, int, int]


class _Head:
    """A sender's queue head while it waits or competes (mutable: one per head)."""

    __slots__ = ("attempts", "frame", "info", "lost", "order", "quiet", "sender", "t_queued")

    def __init__(
        self,
        frame: WireFrame,
        info: _Info,
        order: int,
        quiet: LatencyHistogram | None,
        t_queued: float,
    ) -> None:
        self.frame = frame
        self.quiet = quiet  # where a quiet frame's latency goes; None: handed back
        self.t_queued = t_queued  # the frame's, or a quiet template's own instant
        self.sender = frame.sender
        self.info = info
        self.order = order
        self.lost = False
        self.attempts = 0


class BusMedium:
    """One CAN (FD) bus in bench time (see the module docstring).

    ``bitrate`` / ``data_bitrate``: nominal and data-phase bit rates (bit/s); ``bit_error_rate``
    needs ``rng`` (the caller's seeded stream: nothing is drawn while it is 0).  Bus load is
    accumulated over fixed windows of ``window_s`` starting at t = 0; completed windows are
    handed out by :meth:`drain_windows`.
    """

    def __init__(
        self,
        bitrate: float,
        data_bitrate: float | None = None,
        *,
        bit_error_rate: float = 0.0,
        rng: np.random.Generator | None = None,
        window_s: float = DEFAULT_WINDOW_S,
        max_queue: int = DEFAULT_MAX_QUEUE,
    ) -> None:
        if not bitrate > 0 or (data_bitrate is not None and not data_bitrate > 0):
            raise ValueError(f"expected bit rates > 0, got {bitrate}, {data_bitrate}")
        if not 0.0 <= bit_error_rate < 1.0:
            raise ValueError(f"expected a bit error rate in [0, 1), got {bit_error_rate}")
        if bit_error_rate > 0 and rng is None:
            raise ValueError("a bit error rate > 0 needs a random generator")
        if not window_s > 0:
            raise ValueError(f"expected a load window > 0 s, got {window_s}")
        self.bitrate = float(bitrate)
        self.data_bitrate = float(data_bitrate or bitrate)
        self.bit_error_rate = float(bit_error_rate)
        self._log1m_ber = math.log1p(-bit_error_rate) if bit_error_rate > 0 else 0.0
        self._rng = rng
        self.window_s = float(window_s)
        self.max_queue = max_queue
        self.now = 0.0
        self.counters = MediumCounters()
        self.tec: dict[str, int] = {}
        self.rec: dict[str, int] = {}
        # per sender: (frame, quiet histogram or None, t_queued); a template's t_queued is
        # its own
        self._queues: dict[str, deque[tuple[WireFrame, LatencyHistogram | None, float]]] = {}
        self._blocked: dict[str, float] = {}  # sender -> earliest next SOF (suspend, bus-off)
        self._future: list[tuple[float, int, _Head]] = []  # heads not yet ready, by time
        self._ready: list[tuple[int, int, _Head]] = []  # heads competing, by arbitration key
        self._order = 0
        self._idle_at = 0.0  # the bus is free for a SOF from this instant
        self._inflight: _Head | None = None  # on the wire, good: SOF and EOF-end times
        self._inflight_start = 0.0
        self._inflight_end = 0.0
        self.quiet_latency = LatencyHistogram(1.0 / self.bitrate)
        self._info: dict[tuple[object, ...], _Info] = {}
        self._template_info: dict[int, tuple[WireFrame, _Info]] = {}  # id -> (template, info)
        self._win_index = 0
        self._win_edge = self.window_s  # end of the current load window
        self._win_busy = 0.0
        self._windows: list[float] = []
        self._t_bit = 1.0 / self.bitrate
        self.tap: Callable[[WireFrame, float], None] | None = None
        """Called with every frame sent without error and its delivery time (the end of its
        EOF), in bus order, as it starts: :class:`~hilbench.core.wirelog.WireLog`."""

    @property
    def quiet_frames(self) -> int:
        """Quiet frames delivered that were not given a histogram of their own (the
        background traffic): the count of :attr:`quiet_latency`."""
        return self.quiet_latency.count

    # -- the caller's side ------------------------------------------------------------------

    def submit(self, frame: WireFrame, *, quiet: bool = False) -> bool:
        """Queue ``frame`` at its sender (False: the queue was full, the frame dropped).

        A ``quiet`` frame (background traffic nobody acts on) is delivered without being
        handed back: it is counted in :attr:`quiet_frames` and its latency in
        :attr:`quiet_latency`, which spares the caller one round trip per frame.
        """
        return self._enqueue(frame, self.quiet_latency if quiet else None, frame.t_queued)

    def submit_quiet(
        self, template: WireFrame, t_queued: float, latency: LatencyHistogram | None = None
    ) -> bool:
        """:meth:`submit` of a quiet frame ``template`` queued at ``t_queued`` (its own
        ``t_queued`` ignored): the same as submitting a copy with that time, without making
        the copy -- a periodic restbus offers one template per message, thousands of times.

        ``latency``: the histogram its latency goes to instead of :attr:`quiet_latency` (a
        frame of the caller's own that nobody reacts to); such a frame is not counted in
        :attr:`quiet_frames`."""
        hist = self.quiet_latency if latency is None else latency
        return self._enqueue(template, hist, t_queued)

    def _enqueue(self, frame: WireFrame, hist: LatencyHistogram | None, t_queued: float) -> bool:
        if t_queued < self.now - 1e-12:
            raise ValueError(
                f"frame 0x{frame.arbitration_id:X} queued at {t_queued} s, "
                f"before the medium's time {self.now} s"
            )
        queue = self._queues.get(frame.sender)
        if queue is None:
            queue = self._queues[frame.sender] = deque()
            self.tec.setdefault(frame.sender, 0)
            self.rec.setdefault(frame.sender, 0)
        if len(queue) >= self.max_queue:
            self.counters.queue_drops += 1
            return False
        queue.append((frame, hist, t_queued))
        if len(queue) == 1:
            self._push_head(frame, hist, t_queued)
        return True

    def submit_quiet_many(self, items: Iterable[tuple[float, WireFrame]]) -> int:
        """:meth:`submit_quiet` of each (t_queued, template) in turn, into
        :attr:`quiet_latency` (a time before the medium's is taken as its time); the number
        dropped on full queues.  One call for a restbus source's frames of a period: the
        same queues and order as one :meth:`submit_quiet` per frame, without the calls."""
        queues, hist, max_queue = self._queues, self.quiet_latency, self.max_queue
        push_head = self._push_head
        dropped = 0
        for t_item, template in items:
            t = t_item if t_item > self.now else self.now
            sender = template.sender
            queue = queues.get(sender)
            if queue is None:
                queue = queues[sender] = deque()
                self.tec.setdefault(sender, 0)
                self.rec.setdefault(sender, 0)
            if len(queue) >= max_queue:
                dropped += 1
                continue
            queue.append((template, hist, t))
            if len(queue) == 1:
                push_head(template, hist, t)
        self.counters.queue_drops += dropped
        return dropped

    def next_delivery(self, until: float) -> Delivery | None:
        """The next frame delivered at or before ``until``, or None (then :attr:`now` = until).

        Arbitrations at instants before ``until`` are decided on the way; after a delivery
        :attr:`now` is its delivery time, and the caller may submit frames from then on.
        """
        while True:
            inflight = self._inflight
            if inflight is not None:
                t_end = self._inflight_end
                if t_end > until:
                    break
                self._inflight = None
                if t_end > self.now:
                    self.now = t_end
                frame = inflight.frame
                hist = inflight.quiet
                if hist is None:
                    return Delivery(frame, self._inflight_start, t_end, inflight.attempts)
                hist.add(t_end - inflight.t_queued)
                continue
            if self._ready:
                s = self._idle_at
            elif self._future:
                s = self._future[0][0]
                if self._idle_at > s:
                    s = self._idle_at
            else:
                break
            if s >= until:
                break
            self._arbitrate(s, until)
        if until > self.now:
            self.now = until
        return None

    def next_event(self) -> float | None:
        """When the bus next does something: the end of the frame on the wire, else the next
        start of frame (None: nothing queued)."""
        if self._inflight is not None:
            return self._inflight_end
        if self._ready or not self._future:
            return self._idle_at if self._ready else None
        s = self._future[0][0]
        return s if s > self._idle_at else self._idle_at

    def deliveries_until(self, until: float) -> list[Delivery]:
        """Every delivery up to ``until`` when the caller does not react to any of them."""
        out = []
        while (d := self.next_delivery(until)) is not None:
            out.append(d)
        return out

    def drain_windows(self) -> list[float]:
        """Loads (0-1) of the windows completed since the last call, in time order."""
        self._close_windows(self.now)
        out, self._windows = self._windows, []
        return out

    def queued(self) -> int:
        """Frames waiting in all queues (the one on the wire included until it is delivered)."""
        return sum(len(q) for q in self._queues.values())

    def error_state(self, node: str) -> str:
        """``"active"``, ``"passive"`` or ``"bus-off"`` of a node known to the medium."""
        tec, rec = self.tec.get(node, 0), self.rec.get(node, 0)
        if tec >= _BUS_OFF:
            return "bus-off"
        return "passive" if tec >= _ERROR_PASSIVE or rec >= _ERROR_PASSIVE else "active"

    # -- the bus's side ---------------------------------------------------------------------

    def _push_head(self, frame: WireFrame, quiet: LatencyHistogram | None, t_queued: float) -> None:
        cached = self._template_info.get(id(frame)) if quiet is not None else None
        if cached is not None and cached[0] is frame:  # _push, inline: once per restbus frame
            head = _Head(frame, cached[1], self._order, quiet, t_queued)
            self._order += 1
            if self._blocked:
                blocked = self._blocked.get(frame.sender, 0.0)
                if blocked > t_queued:
                    t_queued = blocked
            heapq.heappush(self._future, (t_queued, head.order, head))
            return
        content = (
            frame.arbitration_id,
            frame.data,
            frame.is_extended,
            frame.is_remote,
            frame.is_fd,
            frame.brs,
            frame.dlc,
        )
        info = self._info.get(content)
        if info is None:
            info = self._frame_info(frame, content)
        if quiet is not None:  # a template comes again: its info by identity next time (bounded)
            if len(self._template_info) > 1 << 12:
                self._template_info.clear()
            self._template_info[id(frame)] = (frame, info)
        self._push(frame, info, quiet, t_queued)

    def _push(
        self, frame: WireFrame, info: _Info, quiet: LatencyHistogram | None, t_queued: float
    ) -> None:
        head = _Head(frame, info, self._order, quiet, t_queued)
        self._order += 1
        ready_at = t_queued
        if self._blocked:
            ready_at = max(ready_at, self._blocked.get(frame.sender, 0.0))
        heapq.heappush(self._future, (ready_at, head.order, head))

    def _frame_info(self, frame: WireFrame, content: tuple[object, ...]) -> _Info:
        """(arbitration key, wire time, EOF-end offset, bits before the intermission,
        arbitration-phase bits, data-phase bits) of a frame, computed once per content.
        Without BRS every bit counts as arbitration phase (nominal rate)."""
        nominal, fast = wire_bits(frame)
        wire = nominal / self.bitrate + fast / self.data_bitrate
        eof = wire - INTERMISSION_BITS / self.bitrate
        arb = nominal - _FD_TAIL if fast else nominal - INTERMISSION_BITS
        info = (arbitration_key(frame), wire, eof, nominal + fast - INTERMISSION_BITS, arb, fast)
        if len(self._info) > 1 << 16:  # bounded: a log of random payloads
            self._info.clear()
        self._info[content] = info
        return info

    def _arbitrate(self, s: float, until: float) -> None:
        """Decide the arbitration at ``s`` and start the winner (a quiet frame that ends by
        ``until`` is delivered at once: nobody is waiting for it)."""
        future, ready = self._future, self._ready
        n = len(future)
        if not ready and (
            n < 2 or (future[1][0] > s and (n < 3 or future[2][0] > s))
        ):  # the only head ready: no arbitration to lose
            head = heapq.heappop(future)[2]
        else:
            while future and future[0][0] <= s:
                h = heapq.heappop(future)[2]
                heapq.heappush(ready, (h.info[0], h.order, h))
            head = heapq.heappop(ready)[2]
            for entry in ready:
                entry[2].lost = True
        head.attempts += 1
        _, wire, eof, bits, arb_bits, fast_bits = head.info
        sender = head.sender
        errors = self.bit_error_rate > 0
        if errors and self._hit(head, s, bits, arb_bits, fast_bits):
            return
        end = s + wire
        if self.tap is not None:
            self.tap(head.frame, s + eof)
        if self._win_edge - self.window_s <= s and end <= self._win_edge:
            self._win_busy += wire  # inside the current load window
            self.counters.busy_s += wire
        else:
            self._busy(s, end)
        self._idle_at = end
        t_end = s + eof
        hist = head.quiet
        if hist is not None and t_end <= until:
            if t_end > self.now:
                self.now = t_end
            hist.add(t_end - head.t_queued)
        else:
            self._inflight = head
            self._inflight_start = s
            self._inflight_end = t_end
        counters = self.counters
        counters.frames += 1
        if head.lost:
            counters.arbitration_waits += 1
        if errors:
            self._success_counters(sender)
            if self.error_state(sender) == "passive":
                self._blocked[sender] = end + PASSIVE_SUSPEND_BITS * self._t_bit
        queue = self._queues[sender]
        queue.popleft()
        if queue:
            self._push_head(*queue[0])

    def _error_time(self, pos: int, arb_bits: int, fast_bits: int) -> float:
        """Seconds from SOF to the end of bit ``pos`` (1-based) of a frame."""
        if pos <= arb_bits:
            return pos * self._t_bit
        t = arb_bits * self._t_bit
        in_fast = min(pos - arb_bits, fast_bits)
        t += in_fast / self.data_bitrate
        return t + (pos - arb_bits - in_fast) * self._t_bit

    def _hit(self, head: _Head, s: float, bits: int, arb_bits: int, fast_bits: int) -> bool:
        """Draw a bit error for one transmission of ``bits`` bits (intermission excluded: an
        error there is an overload condition, not a lost frame); on a hit, spend the bus time
        of the bits up to the error and of the error frame, and requeue the frame."""
        rng = self._rng
        if rng is None:  # refused in __init__ when the rate is > 0
            return False
        p_hit = -math.expm1(bits * self._log1m_ber)
        u = float(rng.random())
        if u >= p_hit:
            return False
        # Given a hit, u is uniform on [0, p_hit): the inverse CDF of the first errored bit,
        # P(pos <= i) = 1 - (1 - p)^i, at u gives a truncated geometric position.
        pos = math.ceil(math.log1p(-u) / self._log1m_ber)
        pos = min(max(pos, 1), bits)
        sender = head.sender
        passive = self.error_state(sender) == "passive"
        end = s + self._error_time(pos, arb_bits, fast_bits)
        # the error frame occupies the bus for everyone; an error-passive sender's suspend
        # (8 bits more) holds back that sender alone (below)
        end += error_frame_bits() * self._t_bit
        self._busy(s, end)
        self._idle_at = end
        self.counters.error_frames += 1
        self.tec[sender] = self.tec.get(sender, 0) + 8
        for node in self.rec:
            if node != sender:
                self.rec[node] += 1
        if self.tec[sender] >= _BUS_OFF:
            # bus-off: silent until recovery, then error active with both counters at 0
            self.counters.bus_off += 1
            self.tec[sender] = 0
            self.rec[sender] = 0
            self._blocked[sender] = end + BUS_OFF_RECOVERY_BITS * self._t_bit
            heapq.heappush(self._future, (self._blocked[sender], head.order, head))
        elif passive:
            heapq.heappush(
                self._future, (end + PASSIVE_SUSPEND_BITS * self._t_bit, head.order, head)
            )
        else:
            heapq.heappush(self._ready, (head.info[0], head.order, head))
        return True

    def _success_counters(self, sender: str) -> None:
        tec = self.tec.get(sender, 0)
        if tec > 0:
            self.tec[sender] = tec - 1
        for node, rec in self.rec.items():
            if node != sender and rec > 0:
                # above 127 a good reception sets REC back into 119..127 (ISO 11898-1): 127
                self.rec[node] = 127 if rec > 127 else rec - 1

    def _busy(self, a: float, b: float) -> None:
        """Account the bus busy over [a, b) to the load windows."""
        self.counters.busy_s += b - a
        w = self.window_s
        edge = (self._win_index + 1) * w
        if b <= edge and a >= edge - w:  # inside the current window
            self._win_busy += b - a
            return
        while a < b:
            index = int(a // w)
            if index > self._win_index:
                self._close_windows(index * w)
            edge = (self._win_index + 1) * w
            part = min(b, edge) - a
            self._win_busy += part
            a += part
            if a >= edge:
                self._close_windows(edge)

    def _close_windows(self, t: float) -> None:
        """Complete every window that ends at or before ``t``."""
        w = self.window_s
        while (self._win_index + 1) * w <= t + 1e-12:
            self._windows.append(min(1.0, self._win_busy / w))
            self._win_busy = 0.0
            self._win_index += 1
            self._win_edge = (self._win_index + 1) * w
