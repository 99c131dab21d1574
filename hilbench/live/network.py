"""The live view's bus figures: the load ``bus.log`` puts on the bus, and the target angle's
latency as the SBW's mailbox saw it (docs/toolbox.md, "hilbench live").

* **load**: every data or remote frame of the log at its exact length
  (:func:`hilbench.network.framelen.wire_bits`) and the bus's bit rates
  (:func:`hilbench.network.plan.bus_bitrates`: ``bus.timing``'s, else the DBC's ``Baudrate`` /
  ``BaudrateCANFD``), counted by :class:`hilbench.network.busload.LoadMeter` over intervals of
  the log's own timestamps -- the count of ``hilbench busload bus.log --interval-ms 100``.
  In lockstep the stamps are bench time, so the figure is the load the bench's traffic puts on
  a bus of that rate at real speed; error frames are not counted.
* **latency**: for each latch report (SBW_Status, _StatusEcho, _StatusMailbox, one alive
  counter) that applied a fresh command, the mailbox's ``ArrivalTime`` minus the echoed
  ``SentEcho``: the two crossings of the bus plus the gateway's injected delay, the quantity
  of the run report's histogram (``applied_arrived - applied_sent``), once per applied
  command.  The last :data:`LATENCIES` are kept; the histogram spans their range.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import can
import numpy as np

from hilbench.bus.domain import LatchParts
from hilbench.network.busload import LoadMeter
from hilbench.network.framelen import wire_bits
from hilbench.network.logread import wire_frame

__all__ = ["HIST_BINS", "LATENCIES", "LiveNetwork", "NetworkView"]

#: Latencies the histogram and the quantiles are taken over (the newest).
LATENCIES = 4096
#: Bins of the latency histogram.
HIST_BINS = 24
#: Load intervals, s (the sim's own network windows are 100 ms too: docs/network.md).
INTERVAL_S = 0.1


@dataclass(frozen=True, slots=True)
class NetworkView:
    """The bus figures as of one poll (None: not seen yet)."""

    bitrate: int | None
    data_bitrate: int | None
    interval_ms: float
    load_last: float | None
    """The newest complete interval's load, 0-1."""
    load_mean: float | None
    """Over the whole log so far (busload's ``load_mean``)."""
    load_max: float | None
    """The largest complete interval's load."""
    latencies: int
    """Applied commands seen (all of them; the figures below are of the newest kept)."""
    latency_p50_ms: float | None
    latency_p99_ms: float | None
    latency_max_ms: float | None
    hist: tuple[int, ...]
    """Counts of :data:`HIST_BINS` equal bins from ``hist_lo_ms`` to ``hist_hi_ms``."""
    hist_lo_ms: float | None
    hist_hi_ms: float | None


class LiveNetwork:
    """Pure: :meth:`frame` for each frame of the log, :meth:`latch` for each complete latch
    report, :meth:`view` for the figures.  ``rates`` None: no load figure (no bit rate)."""

    def __init__(self, rates: tuple[int, int] | None, *, keep_intervals: int = 600) -> None:
        self.rates = rates
        self.meter = None if rates is None else LoadMeter(*rates, INTERVAL_S, keep=keep_intervals)
        self._lat: deque[float] = deque(maxlen=LATENCIES)
        self._n_lat = 0
        self.uncounted = 0
        """Frames the load could not count (error frames; a frame no wire length fits; a
        timestamp that is not finite)."""

    def frame(self, frame: can.Message) -> None:
        if self.meter is None:
            return
        if frame.is_error_frame:
            self.uncounted += 1
            return
        try:
            nominal, fast = wire_bits(wire_frame(frame))
            self.meter.add(float(frame.timestamp), nominal, fast)
        except ValueError:  # no wire length fits, or a timestamp that is not finite
            self.uncounted += 1

    def latch(self, parts: LatchParts) -> None:
        st = parts.status
        if not st.fresh or st.no_command:
            return
        lat = parts.mailbox.arrived_s - parts.echo.sent_s
        if math.isfinite(lat) and lat >= 0.0:
            self._lat.append(lat)
            self._n_lat += 1

    def view(self) -> NetworkView:
        m = self.meter
        lat_ms = 1e3 * np.fromiter(self._lat, dtype=np.float64, count=len(self._lat))
        hist: tuple[int, ...] = ()
        lo = hi = p50 = p99 = top = None
        if lat_ms.size:
            lo, hi = float(lat_ms.min()), float(lat_ms.max())
            edges = np.linspace(lo, hi if hi > lo else lo + 1e-3, HIST_BINS + 1)
            hist = tuple(int(c) for c in np.histogram(lat_ms, bins=edges)[0])
            p50 = float(np.quantile(lat_ms, 0.5))
            p99 = float(np.quantile(lat_ms, 0.99))
            top = hi
        return NetworkView(
            bitrate=None if self.rates is None else self.rates[0],
            data_bitrate=None if self.rates is None else self.rates[1],
            interval_ms=1e3 * INTERVAL_S,
            load_last=None if m is None else m.last_complete,
            load_mean=None if m is None else m.mean,
            load_max=None if m is None else m.max_complete,
            latencies=self._n_lat,
            latency_p50_ms=p50,
            latency_p99_ms=p99,
            latency_max_ms=top,
            hist=hist,
            hist_lo_ms=lo,
            hist_hi_ms=hi,
        )
