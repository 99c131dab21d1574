"""The recorder: writes every frame on the bus to ``bus.log`` in ``candump -L`` format.

In lockstep the log's timestamps are virtual (an epoch + simulated time), so two runs with one
seed give the same bytes: the time of a frame is the latest of: the sample time of the last
VEH_Stamp, the release time of a forwarded target angle (its send stamp + the delay its GW_Diag
announced), the latch time of an SBW_Status.  Only frames that pass their E2E check move this
clock (a corrupted forward or a stray frame is stamped with the time of the frame before it).
In realtime the frames' own receive stamps are written.

On a socket bus the recorder is a process of its own reading its socket.  On the in-process
``virtual`` bus it is a **tap** (:meth:`Recorder.start_tap`): each frame is logged in the thread
that sends it, under the bus lock that gives every receiver one order, so the log has the order
a reader thread would see, without a fourth thread woken for every frame; the launcher ends it
(:meth:`Recorder.finish_tap`) after the nodes, so every frame they sent is in the log.

Every line is flushed as it is written, so a recorder killed mid-run leaves a log that is
complete up to its last frame.  A recorder process of ``hilbench run`` (``until`` given) ends
when its launcher says so (``END`` on stdin, sent once every other node process has exited,
so each has said its last word: a realtime VCU may answer the last state after the STOP) or
when stopped (SIGTERM, sent last, after the nodes); a recorder on its own ends at the plant's
STOP (a CLK_Tick with a good CRC and a plausible counter).  Either way it then drains what is
still on its way until the bus has been quiet for ``DRAIN_QUIET_S`` -- however long the
backlog of a slow host takes to read, up to ``bus.stall_s`` (a sender outside the bench that
never falls silent) -- so every frame a node sent is in the log.
"""

from __future__ import annotations

import socket
import threading
import time
from collections import OrderedDict
from pathlib import Path
from typing import Any

import can

from hilbench.bus.domain import StreamGuards
from hilbench.bus.factory import enlarge_socket_rcvbuf
from hilbench.bus.log import CandumpLogWriter
from hilbench.bus.messages import (
    BusMessage,
    ClockTick,
    GwDiag,
    SbwStatus,
    SbwTargetAngle,
    TickPhase,
    VehStamp,
)
from hilbench.bus.wrap import unwrap_s
from hilbench.errors import NodeError
from hilbench.nodes.base import Node, Received, stop_on_sigterm
from hilbench.nodes.relay import RELAY_PRIORITY, BusRelay
from hilbench.scenario.model import Scenario
from hilbench.settings import settings

__all__ = ["Recorder"]

DRAIN_QUIET_S = 0.2
"""A stopped recorder keeps reading until its bus has been quiet this long (s)."""


RCVBUF_BYTES = 8 << 20
"""Receive buffer the recorder asks for on a socket bus (bytes): a flood of foreign frames (a
fuzzer at 1 kHz) or a slow machine must make the recorder late, never make the kernel drop."""


def _enlarge_rcvbuf(bus: can.BusABC) -> int | None:  # socketcan, and udp-netns (its _sock)
    """Give ``bus``'s socket (socketcan) :data:`RCVBUF_BYTES`; the size it got, None if none.

    ``SO_RCVBUFFORCE`` (root) goes past ``net.core.rmem_max``; else ``SO_RCVBUF`` up to it.
    Without the force a vcan0 socket holds ~550 frames at the default 212992-byte
    ``rmem_max`` (768 bytes of kernel memory per classic frame, measured in the vcan VM),
    which a recorder behind a 1 kHz fuzzer on a slow machine overruns: the kernel then drops
    frames for the recorder alone, silently.
    """
    sock = getattr(bus, "socket", None)
    if not isinstance(sock, socket.socket):
        sock = getattr(bus, "_sock", None)
    if not isinstance(sock, socket.socket):
        return None
    return enlarge_socket_rcvbuf(sock, RCVBUF_BYTES)


class Recorder(Node):
    #: It logs every frame but reads only these (the log clock and the STOP check): the rest
    #: are written undecoded, which keeps the recorder ahead of a flood of foreign frames.
    decode_only = ("VEH_Stamp", "GW_Diag", "SBW_Status", "CLK_Tick", "SBW_TargetAngle")

    def __init__(
        self,
        scenario: Scenario,
        bus: can.BusABC,
        *,
        path: Path,
        channel_name: str = "vcan0",
        until: threading.Event | None = None,
        relay: BusRelay | None = None,
        **kw: Any,
    ) -> None:
        super().__init__(scenario, bus, **kw)
        self.relay = relay
        """A realtime run on the timed bus: the relay this process runs (nodes.relay); it
        starts before READY and has delivered everything before the log is drained."""
        self.until = until
        """Set by the launcher once every other node has ended (None: end at the STOP)."""
        self.rcvbuf = _enlarge_rcvbuf(bus)
        lockstep = scenario.clock.mode == "lockstep"
        self.writer = CandumpLogWriter(
            path, channel_name, clock=(lambda: self._t) if lockstep else None, flush_every=1
        )
        self._t = 0.0
        self._diag: OrderedDict[int, float] = OrderedDict()
        self.guards = StreamGuards()
        self.frames = 0
        self.tap_error: BaseException | None = None
        """Tap mode: what stopped the logging (e.g. a full disk); the launcher fails the run."""

    def _advance(self, msg: BusMessage | None) -> None:
        if msg is None:
            return
        if isinstance(msg, VehStamp | GwDiag | SbwStatus | ClockTick):
            if not self.guards.judge(msg):
                return
        elif isinstance(msg, SbwTargetAngle) and msg.e2e is not None and not msg.e2e.crc_ok:
            return
        t = self._t
        if isinstance(msg, VehStamp):
            t = unwrap_s(msg.t_s, self._t)
        elif isinstance(msg, GwDiag):
            self._diag[msg.seq] = msg.delay_s
            self._diag.move_to_end(msg.seq)
            while len(self._diag) > 256:
                self._diag.popitem(last=False)
        elif isinstance(msg, SbwTargetAngle):
            t = unwrap_s(msg.sent_s, self._t) + self._diag.get(msg.seq, 0.0)
        elif isinstance(msg, SbwStatus):
            t = unwrap_s(msg.latched_s, self._t)
        self._t = max(self._t, t)

    def _write(self, rx: Received) -> None:
        self._advance(rx.msg)
        self.writer.on_message_received(rx.frame)
        self.frames += 1

    # -- tap mode (in-process bus) ----------------------------------------------------------
    def start_tap(self) -> None:
        """Log the bus from its senders' threads (needs ``bus.set_tap``: InProcessBus)."""
        set_tap = getattr(self.bus, "set_tap", None)
        if set_tap is None:
            raise TypeError(f"recorder: {type(self.bus).__name__} has no tap (in-process only)")
        set_tap(self._on_tap)
        if self.relay is not None:
            self.relay.start()
        self.ready()

    def _on_tap(self, frame: can.Message) -> None:
        if self.tap_error is not None:
            return
        try:
            self._write(self.ingest(frame))
        except Exception as exc:  # the sender must not fail for the log
            self.tap_error = exc

    def report_stats(self) -> dict[str, Any]:
        out = super().report_stats()
        if self.rcvbuf is not None:
            out["rcvbuf_bytes"] = self.rcvbuf  # as the kernel reports it (twice the grant)
        if self.relay is not None:
            out["network"] = self.relay.summary()
        return out

    def _close_relay(self) -> None:
        """Let the relay deliver what it holds, then end it (a relay that failed fails the
        recorder: its error is the run's)."""
        if self.relay is None:
            return
        self.relay.close()
        if self.relay.error is not None:
            raise NodeError(f"recorder: the bus-timing relay failed: {self.relay.error}")

    def finish_tap(self) -> None:
        """Stop logging and close the log (after the nodes have stopped and the relay has
        delivered what it held)."""
        self.end_relay_tap()
        self.bus.set_tap(None)  # type: ignore[attr-defined]
        self.writer.stop()

    def end_relay_tap(self) -> None:
        """Tap mode: the relay delivers what it holds and ends (once the nodes have stopped,
        before their counts are taken); a failed relay is the recorder's :attr:`tap_error`."""
        try:
            self._close_relay()
        except NodeError as exc:
            self.tap_error = self.tap_error or exc

    # -- thread / process mode ----------------------------------------------------------------
    def run(self) -> None:
        with stop_on_sigterm(self.stop_event):
            self._run()

    def _run(self) -> None:
        if self.relay is not None:
            rt = self.scn.clock.mode == "realtime" and settings().rt != "off"
            # its own process: the relay must not wait on this one's GIL (nodes.relay)
            self.relay.start(RELAY_PRIORITY if rt else None, own_process=True)
        self.ready()
        until = self.until
        try:
            while not self.stop_event.is_set() and not (until is not None and until.is_set()):
                rx = self.recv(0.1)
                if rx is None:
                    continue
                msg = rx.msg
                ok = isinstance(msg, ClockTick) and self.guards.check(msg).accepted
                self._write(rx)
                stop = ok and isinstance(msg, ClockTick) and msg.phase == TickPhase.STOP
                if stop and until is None:
                    break
            # after STOP (or a stop): what the nodes sent before they noticed is still queued
            # (first in the relay, on a timed bus: its deliveries are read while it empties)
            if self.relay is not None:
                closing = threading.Thread(target=self.relay.close, daemon=True)
                closing.start()
                while closing.is_alive():
                    rx = self.recv(0.01)
                    if rx is not None:
                        self._write(rx)
                self._close_relay()
            self._drain()
        finally:
            self.writer.stop()

    def _drain(self) -> None:
        """Log what is still on the way (the nodes stopped before the recorder)."""
        end = time.monotonic() + self.scn.bus.stall_s
        while time.monotonic() < end:
            rx = self.recv(DRAIN_QUIET_S)
            if rx is None:
                return
            self._write(rx)
