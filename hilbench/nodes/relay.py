"""The timed bus of a realtime bench, in wall time (docs/network.md, "The realtime bench on the
timed bus").

With ``bus.timing`` in a realtime run every bench node sends through a :class:`RelayedBus`:
its frames go, over a local stream socket, to the :class:`BusRelay` in the recorder's process
(the process that starts first and ends last; a thread of ``hilbench run`` on ``virtual``),
which runs the pure :class:`~hilbench.core.relay.RelayCore` in bench time (wall time since
the plant's START, which the relay hears of first, / the dilation) and puts every frame,
restbus included, on the host bus at its delivery time.  The nodes read the host bus as
before.  The lockstep clock frames (``CLK_*``: START and STOP of a realtime run) go to the
host bus directly: no car's bus carries them, and they set each node's time origin.

The socket is an abstract Unix address derived from the run directory, so the nodes find the
relay without being told (all bench processes of a run share one network namespace: on
udp-netns the private one).  A node that cannot reach the relay fails its send with the
relay's address in the error (a run failure naming the node); the relay's own lateness
against the delivery times (what the host's scheduling adds) is reported in the run's
``network`` block under ``relay``.
"""

from __future__ import annotations

import contextlib
import hashlib
import select
import socket
import threading
import time
from pathlib import Path
from typing import Any

import can

from hilbench.bus.codec import Codec
from hilbench.bus.relaywire import RECORD, pack_record, unpack_record
from hilbench.core.network import BENCH_NODES
from hilbench.core.relay import RelayCore, relay_core
from hilbench.metrics.sketch import QuantileSketch
from hilbench.realtime.sched import take_fifo
from hilbench.scenario import Scenario

__all__ = [
    "RELAY_PRIORITY",
    "BusRelay",
    "RelayBehindError",
    "RelayedBus",
    "build_relay",
    "relay_address",
]

_SEND_RETRIES = 200  # host-bus sends refused for a full transmit queue: retried 1 ms apart
_IDLE_WAKE_S = 0.05  # the relay looks at its flags at least this often (wall s)
RELAY_PRIORITY = 50
"""SCHED_FIFO priority of the relay thread in a realtime run's recorder process: below every
node (gateway 80, plant 70, VCU 60), so a relay that cannot keep up with its bus on a slow
host falls behind (reported, ``late_ms``) rather than starve the nodes; above everything
else (the recorder's reading, SCHED_OTHER)."""


def relay_address(out_dir: Path) -> str:
    """The relay's abstract Unix socket address of the run writing ``out_dir``."""
    digest = hashlib.sha256(str(out_dir.resolve()).encode()).hexdigest()[:24]
    return f"\0hilbench-relay-{digest}"


class RelayedBus:
    """A node's bus on a realtime timed bench: sends go to the relay (``direct_ids``, the
    clock frames, to the host bus), everything else is the host bus's."""

    def __init__(self, inner: Any, address: str, node: str, direct_ids: frozenset[int]) -> None:
        self._inner = inner
        self._address = address
        self._sender = BENCH_NODES.index(node)
        self._direct = direct_ids
        self._sock: socket.socket | None = None

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        if not msg.is_extended_id and msg.arbitration_id in self._direct:
            # the relay's clock starts with the run: it hears of the first clock frame (the
            # plant's START) before the nodes do
            self._to_relay(pack_record(msg, self._sender, clock=True))
            self._inner.send(msg, timeout)
            return
        self._to_relay(pack_record(msg, self._sender))

    def _to_relay(self, record: bytes) -> None:
        try:
            if self._sock is None:
                sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
                try:
                    sock.connect(self._address)
                except OSError:
                    sock.close()
                    raise
                self._sock = sock
            self._sock.sendall(record)
        except OSError as exc:
            where = self._address.lstrip("\0")
            raise can.CanOperationError(
                f"the bus-timing relay {where} is gone ({exc}; the recorder reports why)"
            ) from exc

    def shutdown(self) -> None:
        if self._sock is not None:
            with contextlib.suppress(OSError):
                self._sock.close()
            self._sock = None
        self._inner.shutdown()


class RelayBehindError(RuntimeError):
    """The relay cannot put the frames on the host bus as fast as the modelled bus delivers
    them."""


class BusRelay:
    """The relay: frames from the nodes onto the medium, deliveries onto the host bus.

    ``behind_limit_s``: a frame that goes out later than this after its delivery time (wall
    s) stops the relay with :class:`RelayBehindError` (the run then fails naming it)."""

    def __init__(
        self,
        core: RelayCore,
        host: Any,
        address: str,
        *,
        dilation: float = 1.0,
        behind_limit_s: float = 60.0,
    ) -> None:
        self.behind_limit_s = float(behind_limit_s)
        self.core = core
        self.host = host
        self.address = address
        self.dilation = float(dilation)
        self._listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        try:
            self._listener.bind(address)
            self._listener.listen(16)
        except OSError:
            self._listener.close()
            raise
        self._listener.setblocking(False)
        self._conns: dict[socket.socket, bytearray] = {}
        self._origin = 0.0
        self.started = False
        """True from the first record on (the plant's START: bench time 0)."""
        self._finishing = threading.Event()
        self._closed = False
        self._priority: int | None = None
        self.sched = "SCHED_OTHER"
        self._thread: threading.Thread | None = None
        self.error: BaseException | None = None
        self.late = QuantileSketch(1e-2, max_bins=2048)
        self.frames_out = 0
        self.send_retries = 0

    # -- life --------------------------------------------------------------------------------
    def start(self, priority: int | None = None) -> None:
        """Start listening; bench time 0 (and the restbus) comes with the first frame a node
        hands over (the plant's START).  ``priority``: the relay thread's SCHED_FIFO priority
        where the kernel permits it (a node process of a realtime run)."""
        self._priority = priority
        self._thread = threading.Thread(target=self._guarded, name="hilbench-relay", daemon=True)
        self._thread.start()

    def close(self) -> None:
        """The run is over: the restbus stops, what is queued goes out at its delivery time,
        then the relay ends (its socket and host bus closed)."""
        if self._closed:
            return
        self._closed = True
        self._finishing.set()
        if self._thread is not None:
            self._thread.join()
        for conn in list(self._conns):
            with contextlib.suppress(OSError):
                conn.close()
        self._conns.clear()
        with contextlib.suppress(OSError):
            self._listener.close()
        with contextlib.suppress(Exception):
            self.host.shutdown()

    def _guarded(self) -> None:
        if self._priority is not None:  # this thread only (Linux: pid 0 is the thread)
            self.sched, refused = take_fifo(self._priority)
            if refused is not None:
                self.sched += f" (SCHED_FIFO refused: {refused})"
        try:
            self._run()
        except Exception as exc:  # reported by the recorder; the nodes' sends then fail
            self.error = exc
            with contextlib.suppress(OSError):
                self._listener.close()
            for conn in list(self._conns):
                with contextlib.suppress(OSError):
                    conn.close()

    # -- the loop ----------------------------------------------------------------------------
    def _now(self) -> float:
        return (time.time() - self._origin) / self.dilation

    def _run(self) -> None:
        core, dil = self.core, self.dilation
        while True:
            if self._finishing.is_set():
                core.finish()
                if not self.started or core.idle():
                    return
            due = core.next_due() if self.started else None
            wait = _IDLE_WAKE_S if due is None else (due - self._now()) * dil
            wait = min(max(wait, 0.0), _IDLE_WAKE_S)
            readable, _, _ = select.select([self._listener, *self._conns], [], [], wait)
            for sock in readable:
                if sock is self._listener:
                    self._accept()
                else:
                    self._read(sock)
            if not self.started:
                continue
            t = self._now()
            for t_del, msg in core.take_due(t):
                self._emit(msg)
                late = time.time() - (self._origin + t_del * dil)
                self.late.add(late if late > 0.0 else 0.0)
                if late > self.behind_limit_s:
                    raise RelayBehindError(
                        f"it fell {late:.1f} s behind the bus's delivery times (limit "
                        f"bus.stall_s = {self.behind_limit_s:g} s): this host cannot carry "
                        "the bus in real time; raise clock.dilation (or use auto)"
                    )

    def _accept(self) -> None:
        with contextlib.suppress(BlockingIOError):
            while True:
                conn, _ = self._listener.accept()
                conn.setblocking(False)
                self._conns[conn] = bytearray()

    def _read(self, conn: socket.socket) -> None:
        buf = self._conns[conn]
        try:
            chunk = conn.recv(1 << 16)
        except BlockingIOError:
            return
        except OSError:
            chunk = b""
        if not chunk:  # the node closed its end
            del self._conns[conn]
            conn.close()
            return
        buf += chunk
        size = RECORD.size
        n = len(buf) // size
        for i in range(n):
            sender, msg, clock = unpack_record(bytes(buf[i * size : (i + 1) * size]))
            if not self.started:
                self._start_clock()
            if clock:
                continue
            node = BENCH_NODES[sender] if sender < len(BENCH_NODES) else "?"
            self.core.submit(self._now(), msg, node)
        del buf[: n * size]

    def _start_clock(self) -> None:
        """Bench time 0 (and the restbus) is now: the first record, the plant's START."""
        self._origin = time.time()
        self.started = True

    def _emit(self, msg: can.Message) -> None:
        for _ in range(_SEND_RETRIES):
            try:
                self.host.send(msg)
                self.frames_out += 1
                return
            except can.CanOperationError:  # the host's transmit queue is full: wait for it
                self.send_retries += 1
                time.sleep(0.001)
        self.host.send(msg)  # the last try raises what the host says
        self.frames_out += 1

    # -- the record --------------------------------------------------------------------------
    def summary(self) -> dict[str, object]:
        """The run's ``network`` block, with the relay's own figures under ``relay``."""
        out = self.core.net.summary()
        sk = self.late
        out["relay"] = {
            "frames_in": self.core.frames_in,
            "frames_out": self.frames_out,
            "send_retries": self.send_retries,
            "sched": self.sched,
            "late_ms": {
                "p50": 1e3 * (sk.quantile(0.5) or 0.0),
                "p99": 1e3 * (sk.quantile(0.99) or 0.0),
                "max": 1e3 * (sk.max or 0.0),
            },
            "error": None if self.error is None else str(self.error),
        }
        return out


def build_relay(
    scn: Scenario, codec: Codec, host: Any, out_dir: Path, base_dir: Path | None
) -> BusRelay:
    """The relay of a realtime timed run writing ``out_dir``, on the open host bus ``host``."""
    core = relay_core(scn, codec, base_dir)
    return BusRelay(
        core,
        host,
        relay_address(out_dir),
        dilation=scn.clock.factor,
        behind_limit_s=scn.bus.stall_s,
    )


def relayed(bus: Any, role: str, codec: Codec, out_dir: Path) -> RelayedBus:
    """``bus`` of the node ``role`` (vcu, gateway, plant) sending through the run's relay."""
    node = {"vcu": "VCU", "gateway": "GW", "plant": "SBW"}[role]
    direct = frozenset(
        int(m.frame_id) for m in codec.database.messages if m.name.startswith("CLK_")
    )
    return RelayedBus(bus, relay_address(out_dir), node, direct)
