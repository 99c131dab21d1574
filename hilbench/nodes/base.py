"""The node base: owns the bus, the codec, the clock protocol's waiting, heartbeats, shutdown.

Each bench node (VCU, gateway, SBW + plant) is a thin wrapper of its pure core
(``hilbench.core.cores``); it only turns frames into core inputs and core outputs into frames.

Lockstep (virtual time) protocol, one period k (docs/bench.md, "Lockstep (virtual time)"):

1. plant: six VEH_* frames for t_k, then CLK_Tick(k, SAMPLE);
2. VCU: computes, sends VCU_TargetAngle, then CLK_Ack_VCU(k);
3. gateway: on CLK_Ack_VCU(k) sends the GW_Diag frames of the command (delay, faults), then
   forwards (as SBW_TargetAngle) every frame whose release time is before t_k+1, in release
   order, then CLK_Ack_GW(k);
4. plant: on CLK_Ack_GW(k) latches at every SBW cycle start in [t_k, t_k+1), sends the status
   frames of each latch (and SBW_Fault when its counts changed), integrates to t_k+1.

Each node acts only on the frame that hands it the turn, so a bus that delivers frames in one
total order makes the log deterministic.  Heartbeats go out inside the node's own turn (every
``HEARTBEAT_EVERY`` periods), never on a wall-clock timer, for the same reason.  Start-up is out
of band (a node reports ``ready`` to its launcher after its bus is open; the plant starts the
run when told), so nothing nondeterministic reaches the bus.

A turn frame (CLK_Tick, CLK_Ack_*) counts only with a good CRC, a plausible alive counter
and the expected tick index and phase (:meth:`Node.wait_for`): a stray or forged frame cannot
advance the clock.  SIGTERM (in a node process) sets the node's stop event: the node leaves
its loop at the next frame or within 0.2 s, and its ``finally`` blocks still run.
"""

from __future__ import annotations

import contextlib
import ctypes
import dataclasses
import gc
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from types import FrameType
from typing import Any

import can

from hilbench.bus.codec import Codec
from hilbench.bus.domain import StreamGuards
from hilbench.bus.e2e import E2EVerdict
from hilbench.bus.messages import (
    BusMessage,
    ClockAck,
    ClockTick,
    Heartbeat,
    NodeId,
    NodeState,
    TickPhase,
)
from hilbench.errors import HilbenchError, NodeError
from hilbench.metrics.sketch import QuantileSketch
from hilbench.realtime.attribution import Miss
from hilbench.scenario.model import Scenario

__all__ = [
    "HEARTBEAT_EVERY",
    "MISS_KEEP",
    "MISS_LOG",
    "REALTIME_HEARTBEAT_S",
    "Node",
    "NodeStats",
    "Received",
    "clock_frame",
    "current_cpu",
    "stop_on_sigterm",
]

HEARTBEAT_EVERY = 25  # periods between heartbeats (0.5 s at Ts = 20 ms)
REALTIME_HEARTBEAT_S = 0.5
"""Realtime: a heartbeat every this much bench time (x dilation of wall time), and a look at
the launcher every this much wall time.  In bench time, so a dilated run's bus (a timed bus
above all) carries the heartbeats an undilated one does."""
MISS_LOG = 20  # deadline misses kept with their time (the count is never capped)
MISS_KEEP = 10_000  # misses kept whole for their attribution (more are counted, "unrecorded")
_GC_SLACK_S = 0.004  # a manual collection only starts this far (s) before the next deadline


@dataclass(slots=True)
class NodeStats:
    """What a node counts about itself (reported at shutdown, checked against bus.log).

    ``foreign``: frames that are not ours (unknown ID, or one of our IDs with the wrong
    length: ``malformed`` counts those); ``crc_errors`` / ``counter_errors``: frames of ours
    the node refused for a bad CRC / an implausible counter.
    """

    sent: int = 0
    received: int = 0
    foreign: int = 0
    malformed: int = 0
    crc_errors: int = 0
    counter_errors: int = 0
    deadline_misses: int = 0
    by_name: dict[str, int] = field(default_factory=dict)


@dataclass(frozen=True, slots=True)
class Received:
    frame: can.Message
    msg: BusMessage | None


def clock_frame(
    msg: BusMessage,
    kind: type[ClockTick] | type[ClockAck],
    *,
    tick: int | None,
    phases: tuple[TickPhase, ...],
    node: NodeId | None = None,
) -> bool:
    """True if ``msg`` is the turn frame expected: its kind, sender, tick index, phase."""
    if not isinstance(msg, kind):
        return False
    if node is not None and (not isinstance(msg, ClockAck) or msg.node != node):
        return False
    if tick is not None and msg.tick != tick % (1 << 32):
        return False
    return msg.phase in phases


def _libc_sched_getcpu() -> Callable[[], int] | None:
    try:
        fn = ctypes.CDLL(None, use_errno=True).sched_getcpu
    except (OSError, AttributeError):
        return None
    fn.restype = ctypes.c_int
    fn.argtypes = []
    return fn


_SCHED_GETCPU = _libc_sched_getcpu()


def current_cpu() -> int | None:
    """The CPU this thread runs on (glibc's sched_getcpu), None where unknown."""
    if _SCHED_GETCPU is None:
        return None
    cpu = _SCHED_GETCPU()
    return cpu if cpu >= 0 else None


@contextlib.contextmanager
def stop_on_sigterm(stop: threading.Event) -> Iterator[None]:
    """SIGTERM sets ``stop`` while the block runs (only in the main thread of a process)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def on_term(_signum: int, _frame: FrameType | None) -> None:
        stop.set()

    previous = signal.signal(signal.SIGTERM, on_term)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


class Node:
    """A bench node on one bus.  Subclasses implement :meth:`run_lockstep` and
    :meth:`run_realtime`; everything else is here."""

    node_id: NodeId = NodeId.VCU
    #: DBC message names this node reads (None: every frame).  The bus filters the rest (in
    #: the kernel on socketcan), so a node never decodes frames it does not need.
    interest: tuple[str, ...] | None = None
    #: DBC message names this node needs decoded (None: every frame it receives).  Other
    #: frames of ours are only classified (ID and length, :meth:`Codec.classify`) and come
    #: back as ``Received(frame, None)``; the counters stay what decoding would make them.
    decode_only: tuple[str, ...] | None = None

    def __init__(
        self,
        scenario: Scenario,
        bus: can.BusABC,
        *,
        codec: Codec | None = None,
        timeout_s: float | None = None,
        stop: threading.Event | None = None,
        on_ready: Callable[[], None] | None = None,
    ) -> None:
        self.scn = scenario
        self.bus = bus
        self.codec = codec if codec is not None else Codec()
        self.timeout_s = timeout_s
        """The longest wait for a peer's turn frame, s; None (the bench): no wall-clock limit --
        the launcher watches every node's liveness and progress and stops the run by name
        (docs/bench.md, "Wall-clock limits").  A node whose launcher is gone stops too."""
        self._parent = os.getppid()
        self.stop_event = stop if stop is not None else threading.Event()
        self.on_ready = on_ready
        self.stats = NodeStats()
        self.clock_guards = StreamGuards()
        self._hb_alive = 0
        self._beat_dil = 1.0
        self._check_due = self._hb_due = 0.0
        self.state = NodeState.INIT
        self.spin_s = 0.0
        """Realtime: spin (poll) this long before a deadline instead of sleeping, s."""
        self.gc_every_s = 0.0
        """Realtime with automatic gc off: collect in :meth:`wait_until` this often, s (0: no)."""
        self.gc_max_s = 0.0
        self._gc_due = 0.0
        self.misses: list[tuple[float, float]] = []
        """The first deadline misses: (virtual time of the event s, how late ms)."""
        self.miss_records: list[Miss] = []
        """The first :data:`MISS_KEEP` misses whole (hilbench.realtime.attribution)."""
        self.costs: dict[str, QuantileSketch] = {}
        """Realtime: what each period costs this node (s): e.g. ``work`` (thread CPU time of
        its step), ``wait`` (wall time waiting for the next event), ``late`` (wake-up after
        the event's time)."""
        if self.interest is not None:
            ids = sorted({self.codec.frame_id(n) for n in self.interest})
            bus.set_filters([{"can_id": i, "can_mask": 0x7FF, "extended": False} for i in ids])
        self._decode_ids: frozenset[tuple[int, bool]] | None = None
        if self.decode_only is not None:
            self._decode_ids = frozenset((self.codec.frame_id(n), False) for n in self.decode_only)

    # -- sending and receiving ---------------------------------------------------------------
    def send(self, msg: BusMessage, *, timestamp: float = 0.0) -> can.Message:
        frame = self.codec.encode(msg, timestamp=timestamp)
        self.send_frame(frame, name=msg.frame_name())
        return frame

    def send_frame(self, frame: can.Message, *, name: str) -> None:
        try:
            self.bus.send(frame)
        except can.CanError as exc:
            raise NodeError(f"{self.node_id.name}: cannot send {name}: {exc}") from exc
        self.stats.sent += 1
        self.stats.by_name[name] = self.stats.by_name.get(name, 0) + 1

    def recv(self, timeout: float) -> Received | None:
        """One frame (decoded if ours), or None after ``timeout`` s."""
        frame = self.bus.recv(timeout)
        if frame is None:
            return None
        return self.ingest(frame)

    def ingest(self, frame: can.Message) -> Received:
        """A received frame, counted and decoded if ours (what :meth:`recv` returns)."""
        self.stats.received += 1
        ids = self._decode_ids
        try:
            if ids is None or (frame.arbitration_id, frame.is_extended_id) in ids:
                msg = self.codec.decode(frame)
            elif self.codec.classify(frame) is not None:
                return Received(frame, None)  # ours, not needed here: not decoded
            else:
                msg = None
        except (HilbenchError, ValueError):
            msg = None
            self.stats.malformed += 1
        if msg is None:
            self.stats.foreign += 1
        return Received(frame, msg)

    def count_refusal(self, crc_ok: bool) -> None:
        """Count one refused frame of ours (bad CRC, else bad counter)."""
        if crc_ok:
            self.stats.counter_errors += 1
        else:
            self.stats.crc_errors += 1

    def wait_for(
        self,
        accept: Callable[[BusMessage], bool],
        handle: Callable[[Received], None],
        what: str,
        *,
        timeout_s: float | None = None,
        hint: str = "",
    ) -> BusMessage:
        """Process frames with ``handle`` until a clock frame satisfies ``accept``; return it.

        A CLK_* frame is only a candidate when its CRC is good and its alive counter
        plausible (its stream's guard); accepting it moves the guard.  Other frames go to
        ``handle``.  Raises NodeError naming ``what`` (and ``hint``) after ``timeout_s``
        (default: the node's; None waits as long as the run is not stopped and the launcher
        lives), or when the run is stopped.
        """
        limit = self.timeout_s if timeout_s is None else timeout_s
        deadline = None if limit is None else time.monotonic() + limit
        while True:
            self.check_alive(what)
            left = 0.2 if deadline is None else deadline - time.monotonic()
            if left <= 0:
                raise NodeError(f"{self.node_id.name}: no {what} within {limit:g} s{hint}")
            rx = self.recv(min(left, 0.2))
            if rx is None or rx.msg is None:
                continue
            msg = rx.msg
            if isinstance(msg, ClockTick | ClockAck):
                verdict = self.clock_guards.check(msg)
                if verdict.accepted and accept(msg):
                    self.clock_guards.update(msg, verdict)
                    return msg
                if not verdict.accepted:
                    self.count_refusal(verdict is not E2EVerdict.BAD_CRC)
                    continue
            handle(rx)

    def check_alive(self, what: str) -> None:
        """Raise NodeError if the run was stopped, or if this node process lost its launcher
        (it was re-parented: nobody is left to stop it), while waiting for ``what``."""
        if self.stop_event.is_set():
            raise NodeError(f"{self.node_id.name}: stopped while waiting for {what}")
        self.check_launcher(f"waiting for {what}")

    def check_launcher(self, what: str) -> None:
        """Raise NodeError if this node process lost its launcher (it was re-parented)."""
        if os.getppid() != self._parent:
            raise NodeError(f"{self.node_id.name}: its launcher is gone ({what})")

    def await_start(self, handle: Callable[[Received], None]) -> float:
        """The start of a realtime run: say READY, handle frames until the plant's START;
        the wall time (``time.time()``) it came."""
        self.ready()

        def started(m: BusMessage) -> bool:
            return clock_frame(m, ClockTick, tick=0, phases=(TickPhase.START,))

        self.wait_for(started, handle, "START from the plant")
        return time.time()

    def is_stop(self, msg: ClockTick | ClockAck) -> bool:
        """True for the plant's STOP (a clock frame its guard accepts) during a realtime run."""
        return self.clock_guards.check(msg).accepted and clock_frame(
            msg, ClockTick, tick=None, phases=(TickPhase.STOP,)
        )

    def wait_until(self, wall: float, handle: Callable[[Received], None]) -> None:
        """Handle frames until wall-clock time ``wall`` (``time.time()`` scale), then return.

        Hybrid wait (realtime): blocking receives (at most 5 ms each) until ``spin_s`` before
        ``wall``, then polling receives (timeout 0) until ``wall``, so the wake-up does not
        depend on the kernel's timer slack.  ``spin_s`` 0 (the default) never spins.
        """
        spin = self.spin_s
        while (left := wall - time.time()) > 0:
            if self.gc_every_s and left > _GC_SLACK_S and time.monotonic() >= self._gc_due:
                self.collect_garbage()
                continue
            rx = self.recv(min(left - spin, 0.005)) if left > spin else self.recv(0.0)
            if rx is not None:
                handle(rx)

    def collect_garbage(self) -> None:
        """A full ``gc.collect()`` now (realtime, automatic collection off: called where the
        next deadline is at least 4 ms away, every ``gc_every_s``); its longest time is kept
        in ``gc_max_s``."""
        t = time.perf_counter()
        gc.collect()
        self.gc_max_s = max(self.gc_max_s, time.perf_counter() - t)
        self._gc_due = time.monotonic() + self.gc_every_s

    def missed(
        self,
        t_s: float,
        *,
        deadline: float,
        seen: float,
        budget_s: float,
        work_cpu_s: float,
        step: str,
        tol_s: float = 0.0,
    ) -> None:
        """Count a deadline miss of the event at virtual time ``t_s``: due at wall time
        ``deadline``, seen late at ``seen`` (``time.time()`` s), after a step named ``step``
        that the design gives ``budget_s`` wall seconds and that used ``work_cpu_s`` of thread
        CPU time.  The first :data:`MISS_LOG` are kept in ``misses`` as (t_s, late_ms), the
        first :data:`MISS_KEEP` whole in ``miss_records`` for their attribution."""
        self.stats.deadline_misses += 1
        late_s = seen - deadline
        if len(self.misses) < MISS_LOG:
            self.misses.append((round(t_s, 6), round(late_s * 1e3, 3)))
        if len(self.miss_records) < MISS_KEEP:
            self.miss_records.append(
                Miss(
                    node=self.node_id.name.lower(),
                    t_s=t_s,
                    deadline=deadline,
                    seen=seen,
                    budget_s=budget_s,
                    work_cpu_s=work_cpu_s,
                    step=step,
                    tol_s=tol_s,
                    cpu=current_cpu(),
                )
            )

    def cost(self, name: str, seconds: float) -> None:
        """Add one period's ``seconds`` to the cost sketch ``name`` (:attr:`costs`)."""
        sketch = self.costs.get(name)
        if sketch is None:
            sketch = self.costs[name] = QuantileSketch(1e-2, max_bins=2048)
        sketch.add(max(seconds, 0.0))

    def costs_ms(self) -> dict[str, dict[str, float]]:
        """p50, p99 and max of every cost sketch, ms (node-ROLE.json ``costs_ms``)."""
        return {
            name: {
                "p50": 1e3 * (sk.quantile(0.5) or 0.0),
                "p99": 1e3 * (sk.quantile(0.99) or 0.0),
                "max": 1e3 * (sk.max or 0.0),
                "n": sk.count,
            }
            for name, sk in sorted(self.costs.items())
            if sk.count
        }

    def report_stats(self) -> dict[str, Any]:
        """What the node reports about itself (node-ROLE.json, metrics.json ``bus.nodes``;
        compared with bus.log); subclasses add their own keys."""
        s = self.stats
        out: dict[str, Any] = {
            "sent": s.sent,
            "received": s.received,
            "foreign": s.foreign,
            "malformed": s.malformed,
            "crc_errors": s.crc_errors,
            "counter_errors": s.counter_errors,
            "deadline_misses": s.deadline_misses,
            "sent_by_name": s.by_name,
        }
        if self.miss_records:
            out["miss_records"] = [dataclasses.asdict(m) for m in self.miss_records]
        if self.costs:
            out["costs_ms"] = self.costs_ms()
        return out

    def heartbeat(self, state: NodeState | None = None) -> None:
        if state is not None:
            self.state = state
        self.send(
            Heartbeat(
                node=self.node_id,
                state=self.state,
                deadline_misses=min(self.stats.deadline_misses, 65535),
            )
        )

    def start_beats(self, t0: float, dilation: float) -> None:
        """Realtime: the run started at wall time ``t0``; :meth:`beat` counts from there."""
        self._beat_dil = dilation
        self._check_due = t0 + REALTIME_HEARTBEAT_S
        self._hb_due = t0 + REALTIME_HEARTBEAT_S * dilation

    def beat(self) -> bool:
        """Realtime, in the node's loop: look at the launcher every
        :data:`REALTIME_HEARTBEAT_S` of wall time and send a heartbeat every that much bench
        time (:meth:`start_beats` first); True if a heartbeat went out."""
        now = time.time()
        if now < self._check_due:
            return False
        self._check_due = now + REALTIME_HEARTBEAT_S
        self.check_launcher("realtime run")
        if now < self._hb_due:
            return False
        self._hb_due = now + REALTIME_HEARTBEAT_S * self._beat_dil
        self.heartbeat()
        return True

    def ready(self) -> None:
        self.state = NodeState.READY
        if self.on_ready is not None:
            self.on_ready()

    # -- the run ---------------------------------------------------------------------------
    def run(self) -> None:
        """Run the scenario's clock mode until the plant's STOP (or an error, or a stop)."""
        with stop_on_sigterm(self.stop_event):
            try:
                if self.scn.clock.mode == "lockstep":
                    self.run_lockstep()
                else:
                    self.run_realtime()
            finally:
                self.finish()

    def run_lockstep(self) -> None:
        raise NotImplementedError

    def run_realtime(self) -> None:
        raise NotImplementedError

    def finish(self) -> None:
        """Write what the node keeps beside the log (subclasses); called once at the end."""

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self.bus.shutdown()
