"""The bench's frames on a bus with timing of its own (docs/network.md, "The bench on the bus").

:class:`BenchNetwork` puts the bench's frames of each period on one
:class:`~hilbench.network.medium.BusMedium`, with the identifiers, payload lengths and FD
flags of the bench's DBC, beside the restbus sources; it keeps the statistics of the run's
``network`` block (bus load over fixed windows, frames, restbus frames, error frames,
arbitration waits, the latency of each message).  Which frames, and when they are queued:

* ``VEH_*`` (6, sender SBW) at each sample time, then the VCU's ``VCU_TargetAngle`` at the
  same instant (the VCU computes on the sampled state in zero time, as in lockstep);
* ``GW_Diag`` and, after the injected delay, ``SBW_TargetAngle`` (sender GW) when the command
  has reached the gateway (store and forward); the forward is queued before the diagnostic
  when both fall on one instant;
* ``SBW_Arrival`` per command taken and ``SBW_Status``, ``SBW_StatusEcho``,
  ``SBW_StatusMailbox`` (sender SBW) at each SBW cycle start; the VCU learns a latch when the
  last of the three reaches it, an arrival with its ``SBW_Arrival``;
* the heartbeats ``HB_*`` every ``HEARTBEAT_EVERY`` periods, as the bench's nodes send them
  (the plant's before its state frames, the VCU's after its command, the gateway's after
  handling that command), not at the DBC's nominal 100 ms.

The lockstep clock frames (``CLK_*``) are not on it: a bus of the real car has no ticks.
Payloads: the exact length of each frame depends on its bytes (stuff bits); the bench's frames
carry a fixed pseudo-random filler of their DBC length here (sha-256 of the name; the two
target-angle frames share one, the forward being a copy), so their stuffing is typical and
their bit count constant (within the stuffing bound of the real bytes).
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, replace
from typing import Any

from hilbench.errors import ConfigError
from hilbench.metrics.sketch import QuantileSketch
from hilbench.network.framelen import fd_dlc
from hilbench.network.latency import LatencyHistogram
from hilbench.network.medium import BusMedium, Delivery
from hilbench.network.periodic import PeriodicSource
from hilbench.network.types import RestbusSource, WireFrame

__all__ = [
    "BENCH_NODES",
    "COMMAND_FRAMES",
    "HEARTBEAT_EVERY",
    "STATE_FRAMES",
    "BenchFrame",
    "BenchNetwork",
    "bench_frames",
]

BENCH_NODES = ("VCU", "GW", "SBW")
#: Periods between two heartbeats of a node: the bench nodes' own rule (tested equal)
HEARTBEAT_EVERY = 25
STATE_FRAMES = (
    "VEH_Stamp",
    "VEH_Position",
    "VEH_Heading",
    "VEH_Velocity",
    "VEH_Steering",
    "VEH_Lateral",
)
STATUS_FRAMES = ("SBW_Status", "SBW_StatusEcho", "SBW_StatusMailbox")
HEARTBEATS = ("HB_VCU", "HB_GW", "HB_SBW")
COMMAND_FRAMES = ("VCU_TargetAngle", "SBW_TargetAngle")
_ON_BUS = (*STATE_FRAMES, *COMMAND_FRAMES, "GW_Diag", "SBW_Arrival", *STATUS_FRAMES, *HEARTBEATS)


@dataclass(frozen=True, slots=True)
class BenchFrame:
    """One bench message as the medium sees it: identifier, filler payload, FD flags, sender."""

    name: str
    arbitration_id: int
    data: bytes
    sender: str
    is_extended: bool = False
    is_fd: bool = False
    brs: bool = False

    def wire(self, t_queued: float, tag: object = None) -> WireFrame:
        """This message as the medium's frame, queued at ``t_queued``."""
        return WireFrame(
            t_queued=t_queued,
            sender=self.sender,
            arbitration_id=self.arbitration_id,
            data=self.data,
            is_extended=self.is_extended,
            is_fd=self.is_fd,
            brs=self.brs,
            tag=tag,
        )


def _filler(name: str, length: int) -> bytes:
    digest = hashlib.sha256(name.encode()).digest()
    return (digest * (length // len(digest) + 1))[:length]


def _attr(message: Any, name: str) -> object:
    attrs = getattr(getattr(message, "dbc", None), "attributes", None) or {}
    attr = attrs.get(name)
    return None if attr is None else attr.value


def bench_frames(db: Any) -> dict[str, BenchFrame]:
    """The bench messages on the timed bus, from a cantools database (the bench's DBC)."""
    out = {}
    for name in _ON_BUS:
        try:
            m = db.get_message_by_name(name)
        except KeyError:
            raise ConfigError(f"bus.dbc_file: the bench's DBC has no message {name}") from None
        sender = (m.senders or ["?"])[0]
        is_fd = bool(m.is_fd)
        length = int(m.length)
        if is_fd:
            fd_dlc(length)  # an FD length, else a ValueError naming it
        brs = is_fd and str(_attr(m, "CANFD_BRS")) == "1"
        out[name] = BenchFrame(
            name=name,
            arbitration_id=int(m.frame_id),
            # the forward carries the command's bytes: one filler for both
            data=_filler("TargetAngle" if name in COMMAND_FRAMES else name, length),
            sender=str(sender),
            is_extended=bool(m.is_extended_frame),
            is_fd=is_fd,
            brs=brs,
        )
    return out


def _summary(hist: LatencyHistogram) -> dict[str, float | None]:
    """p50, p99 and max of a latency histogram, ms (to one nominal bit time)."""
    p50, p99 = hist.quantile(0.5), hist.quantile(0.99)
    return {
        "p50": None if p50 is None else p50 * 1e3,
        "p99": None if p99 is None else p99 * 1e3,
        "max": hist.max_s * 1e3 if hist.count else None,
    }


Handler = Callable[[Delivery, object], None]


class BenchNetwork:
    """The bench's frames and the restbus on one medium, with the run's statistics."""

    def __init__(
        self,
        medium: BusMedium,
        frames: dict[str, BenchFrame],
        restbus: Sequence[RestbusSource] = (),
    ) -> None:
        self.medium = medium
        self.frames = frames
        self.restbus = list(restbus)
        self._handlers: dict[str, Handler] = {}
        self._latency: dict[str, LatencyHistogram] = {}
        self._t_bit = 1.0 / medium.bitrate
        self._load = QuantileSketch()
        self._load_max = 0.0
        self._quiet: dict[str, tuple[WireFrame, LatencyHistogram]] = {}  # name -> template
        self._sends_as_bench: dict[int, bool] = {}  # periodic source -> a sender is a bench
        # node's name (its frames go under "restbus:NAME"); the sources live as long as self
        self._renamed: dict[int, tuple[WireFrame, WireFrame]] = {}  # a restbus template that
        # names a bench node as its sender -> its copy under "restbus:NAME"

    def on(self, name: str, handler: Handler) -> None:
        """Call ``handler(delivery, payload)`` when a frame ``name`` reaches its receivers."""
        self._handlers[name] = handler

    def send(self, name: str, t: float, payload: object = None) -> None:
        """Queue the bench's frame ``name`` at ``t`` (its sender's FIFO).  A frame nobody
        handles (and without payload) goes as a quiet template: its latency is recorded by
        the medium, and it is not handed back (the same bus, one round trip less)."""
        f = self.frames[name]
        if payload is None and name not in self._handlers:
            quiet = self._quiet.get(name)
            if quiet is None:
                template = f.wire(0.0)
                lat = self._latency.setdefault(name, LatencyHistogram(self._t_bit))
                quiet = self._quiet[name] = (template, lat)
            now = self.medium.now
            self.medium.submit_quiet(quiet[0], t if t >= now else now, quiet[1])
            return
        # every frame handed back is the bench's: tag = (name, payload)
        self.medium.submit(f.wire(max(t, self.medium.now), (name, payload)))

    def offer_until(self, t_end: float) -> None:
        """Queue every restbus frame up to ``t_end`` (quiet: counted, not handed back)."""
        medium = self.medium
        submit = medium.submit
        for src in self.restbus:
            if isinstance(src, PeriodicSource):  # templates, no copy per frame
                self._offer_periodic(src, t_end)
                continue
            for frame in src.frames_until(t_end):
                fr = frame
                if fr.t_queued < medium.now or fr.sender in BENCH_NODES:
                    fr = replace(
                        fr,
                        sender=f"restbus:{fr.sender}" if fr.sender in BENCH_NODES else fr.sender,
                        t_queued=max(fr.t_queued, medium.now),
                    )
                submit(fr, quiet=True)

    def _offer_periodic(self, src: PeriodicSource, t_end: float) -> None:
        """:meth:`offer_until` of one periodic source, the same frames at the same times."""
        bench = self._sends_as_bench.get(id(src))
        if bench is None:
            bench = any(m.frame.sender in BENCH_NODES for m in src.messages)
            self._sends_as_bench[id(src)] = bench
        if not bench:
            self.medium.submit_quiet_many(src.timed_until(t_end))
            return
        renamed = self._renamed

        def aliased() -> Iterator[tuple[float, WireFrame]]:
            for t, template in src.timed_until(t_end):
                if template.sender not in BENCH_NODES:
                    yield t, template
                    continue
                alias = renamed.get(id(template))
                if alias is None or alias[0] is not template:
                    alias = (template, replace(template, sender=f"restbus:{template.sender}"))
                    renamed[id(template)] = alias
                yield t, alias[1]

        self.medium.submit_quiet_many(aliased())

    def pump(
        self,
        until: float,
        next_timer: Callable[[], float | None] | None = None,
        fire: Callable[[float], None] | None = None,
    ) -> None:
        """Deliver every frame up to ``until`` in time order, calling the handlers (which may
        send).  ``next_timer`` / ``fire``: the caller's own events (the gateway's releases),
        run in time order with the deliveries; ``fire(t)`` may send frames at ``t``."""
        next_delivery = self.medium.next_delivery
        latency, handlers = self._latency, self._handlers
        while True:
            r = next_timer() if next_timer is not None else None
            due = r is not None and r <= until
            target = r if due and r is not None else until
            d = next_delivery(target)
            if d is None:
                if due and fire is not None:
                    fire(target)
                    continue
                break
            # only the bench's frames come back (the restbus is quiet): tag = (name, payload)
            frame = d.frame
            tag: tuple[str, object] = frame.tag  # type: ignore[assignment]
            name, payload = tag
            lat = latency.get(name)
            if lat is None:
                lat = latency[name] = LatencyHistogram(self._t_bit)
            lat.add(d.t_delivered - frame.t_queued)
            handler = handlers.get(name)
            if handler is not None:
                handler(d, payload)
        self.take_windows()

    def take_windows(self) -> None:
        """Fold the load windows the medium completed into the statistics."""
        self._take_windows(self.medium.drain_windows())

    def _take_windows(self, loads: Iterable[float]) -> None:
        for load in loads:
            self._load.add(load)
            self._load_max = max(self._load_max, load)

    def summary(self) -> dict[str, object]:
        """The ``network`` block of metrics.json (docs/metrics.md)."""
        c = self.medium.counters
        latency = {
            name: _summary(self._latency[name])
            for name in sorted(self._latency)
            if self._latency[name].count  # a frame still queued at the end: none delivered
        }
        if self.medium.quiet_latency.count:
            latency["restbus"] = _summary(self.medium.quiet_latency)
        windows = self._load.count
        return {
            "bitrate": self.medium.bitrate,
            "data_bitrate": self.medium.data_bitrate,
            "bit_error_rate": self.medium.bit_error_rate,
            "window_ms": self.medium.window_s * 1e3,
            "windows": windows,
            "load": {
                "mean": self._load.mean,
                "p99": self._load.quantile(0.99),
                "max": self._load_max if windows else None,
            },
            "frames": c.frames,
            "restbus_frames": self.medium.quiet_frames,
            "error_frames": c.error_frames,
            "arbitration_waits": c.arbitration_waits,
            "queue_drops": c.queue_drops,
            "bus_off": c.bus_off,
            "latency_ms": latency,
        }
