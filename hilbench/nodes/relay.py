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
import json
import os
import select
import socket
import threading
import time
from pathlib import Path
from typing import Any

import can

from hilbench.bus.codec import Codec
from hilbench.bus.relaywire import RECORD, Record, pack_record, unpack_record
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
NODE_SEND_BUFFER = 8 << 20
"""Bytes a node's link to the relay may hold unread: some 20 000 records (measured here; the
default buffer holds 278, then the node's send waits for the relay to read)."""
RELAY_KEPT_SHARE = 0.25
"""The relay kept the timed bus when 99 % of its frames went onto the host bus within this
share of a sample period (Ts x dilation of wall time) of their delivery times: beyond it the
delays the controller meets are the host's as much as the bus's (``network.relay.kept``)."""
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
        sent = time.time()
        if not msg.is_extended_id and msg.arbitration_id in self._direct:
            # the relay's clock starts with the run: it hears of the first clock frame (the
            # plant's START) before the nodes do, and its stamp is bench time 0
            self._to_relay(pack_record(msg, self._sender, sent, clock=True))
            self._inner.send(msg, timeout)
            return
        self._to_relay(pack_record(msg, self._sender, sent))

    def _to_relay(self, record: bytes) -> None:
        try:
            if self._sock is None:
                sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
                try:
                    _large_send_buffer(sock)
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


def _large_send_buffer(sock: socket.socket) -> None:
    """Room for ``NODE_SEND_BUFFER`` bytes of records on the way to the relay, so a node is
    not held in its send by a relay the host has not scheduled for a while (beyond
    ``net.core.wmem_max`` where the process may: SO_SNDBUFFORCE, as root)."""
    force = getattr(socket, "SO_SNDBUFFORCE", 32)
    try:
        sock.setsockopt(socket.SOL_SOCKET, force, NODE_SEND_BUFFER)
    except OSError:
        with contextlib.suppress(OSError):
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, NODE_SEND_BUFFER)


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
        ts_s: float = 0.02,
    ) -> None:
        self.behind_limit_s = float(behind_limit_s)
        self.kept_bound_s = RELAY_KEPT_SHARE * ts_s * dilation
        """The p99 lateness (wall s) within which the relay kept the bus."""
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
        self.intake = QuantileSketch(1e-2, max_bins=2048)
        """Wall s from a node's send to the relay reading its record."""
        self.send_time = QuantileSketch(1e-2, max_bins=2048)
        """Wall s each host-bus send took."""
        self.wake = QuantileSketch(1e-2, max_bins=2048)
        """Wall s each timed wait of the relay overslept."""
        self.cpu_s = 0.0
        """The relay thread's CPU time (s), once it has ended."""
        self.frames_out = 0
        self.send_retries = 0
        self._finish_fd: int | None = None
        """In the relay's own process: the pipe whose byte (or end) says finish."""
        self._child: tuple[int, int, int] | None = None
        self._child_summary: dict[str, Any] | None = None

    # -- life --------------------------------------------------------------------------------
    def start(self, priority: int | None = None, *, own_process: bool = False) -> None:
        """Start listening; bench time 0 (and the restbus) comes with the first frame a node
        hands over (the plant's START).  ``priority``: the relay's SCHED_FIFO priority where
        the kernel permits it (a node process of a realtime run).

        ``own_process``: run it in a child process (forked now, before the caller starts any
        thread) rather than a thread of this one: a thread shares the GIL with the
        recorder's reading, so a recorder the host does not schedule (SCHED_OTHER, below
        every node) would hold the relay at each hand-over of the GIL: in the VM beside two
        busy loops that came to seconds of lateness.  :meth:`close` then ends the child and
        takes its figures."""
        self._priority = priority
        if own_process:
            self._fork()
            return
        self._thread = threading.Thread(target=self._guarded, name="hilbench-relay", daemon=True)
        self._thread.start()

    def _fork(self) -> None:
        fin_r, fin_w = os.pipe()
        out_r, out_w = os.pipe()
        pid = os.fork()
        if pid == 0:  # the relay's process: runs until the parent says finish (or dies)
            code = 0
            payload = b""
            try:
                os.close(fin_w)
                os.close(out_r)
                self._finish_fd = fin_r
                self._guarded()
                payload = json.dumps(self._own_summary(), default=_plain).encode()
            except BaseException as exc:  # the parent reports it
                payload = json.dumps({"fatal": f"{type(exc).__name__}: {exc}"}).encode()
                code = 1
            finally:
                with contextlib.suppress(OSError):
                    view = memoryview(payload)
                    while view:
                        view = view[os.write(out_w, view) :]
                os._exit(code)
        os.close(fin_r)
        os.close(out_w)
        self._child = (pid, fin_w, out_r)
        self._listener.close()  # the child listens; the host bus is the child's to send on

    def _end_child(self) -> None:
        """Tell the relay's process to finish, take its figures, reap it."""
        assert self._child is not None
        pid, fin_w, out_r = self._child
        self._child = None
        with contextlib.suppress(OSError):
            os.write(fin_w, b"x")
        os.close(fin_w)
        chunks = []
        while chunk := os.read(out_r, 1 << 16):
            chunks.append(chunk)
        os.close(out_r)
        _, status = os.waitpid(pid, 0)
        try:
            got = json.loads(b"".join(chunks) or b"{}")
        except ValueError:
            got = {}
        if "network" in got:
            self._child_summary = got["network"]
            err = got["network"].get("relay", {}).get("error")
            if err is not None:
                self.error = RuntimeError(err)
        else:
            why = got.get("fatal") or f"its process ended with status {status} and no figures"
            self.error = RuntimeError(why)

    def close(self) -> None:
        """The run is over: the restbus stops, what is queued goes out at its delivery time,
        then the relay ends (its socket and host bus closed)."""
        if self._closed:
            return
        self._closed = True
        self._finishing.set()
        if self._child is not None:
            self._end_child()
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
        c0 = time.thread_time()
        try:
            self._run()
        except Exception as exc:  # reported by the recorder; the nodes' sends then fail
            self.error = exc
            with contextlib.suppress(OSError):
                self._listener.close()
            for conn in list(self._conns):
                with contextlib.suppress(OSError):
                    conn.close()
        finally:
            self.cpu_s = time.thread_time() - c0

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
            w0 = time.perf_counter()
            fds: list[Any] = [self._listener, *self._conns]
            if self._finish_fd is not None:
                fds.append(self._finish_fd)
            readable, _, _ = select.select(fds, [], [], wait)
            if not readable:  # woken by the timeout: how much later than asked
                over = time.perf_counter() - w0 - wait
                self.wake.add(over if over > 0.0 else 0.0)
            records: list[Record] = []
            for sock in readable:
                if sock is self._listener:
                    self._accept()
                elif sock is self._finish_fd:
                    self._finishing.set()
                    self._finish_fd = None  # read once: the loop now sees the flag
                else:
                    self._read(sock, records)
            if records:
                self._take_in(records)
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

    def _read(self, conn: socket.socket, into: list[Record]) -> None:
        """Read what ``conn`` holds; its whole records go to ``into``."""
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
        into.extend(unpack_record(bytes(buf[i * size : (i + 1) * size])) for i in range(n))
        del buf[: n * size]

    def _take_in(self, records: list[Record]) -> None:
        """The records of one read, every node's, onto the medium in the order they were
        sent, each at its send time: a relay that reads late does not move a frame later on
        the modelled bus (unless the medium has already run past its send time: then it
        joins its queue at the medium's time, and the wait counts as queueing)."""
        records.sort(key=lambda r: r.sent)
        now = time.time()
        for rec in records:
            if not self.started:
                self._start_clock(rec.sent)
            self.intake.add(max(now - rec.sent, 0.0))
            if rec.clock:
                continue
            sender = rec.sender
            node = BENCH_NODES[sender] if sender < len(BENCH_NODES) else "?"
            t = (rec.sent - self._origin) / self.dilation
            self.core.submit(t if t > 0.0 else 0.0, rec.msg, node)

    def _start_clock(self, sent: float) -> None:
        """Bench time 0 (and the restbus) is when the first record was sent: the plant's
        START, sent at the plant's own time origin."""
        self._origin = sent
        self.started = True

    def _emit(self, msg: can.Message) -> None:
        for _ in range(_SEND_RETRIES):
            try:
                s0 = time.perf_counter()
                self.host.send(msg)
                self.send_time.add(time.perf_counter() - s0)
                self.frames_out += 1
                return
            except can.CanOperationError:  # the host's transmit queue is full: wait for it
                self.send_retries += 1
                time.sleep(0.001)
        self.host.send(msg)  # the last try raises what the host says
        self.frames_out += 1

    # -- the record --------------------------------------------------------------------------
    def summary(self) -> dict[str, object]:
        """The run's ``network`` block, with the relay's own figures under ``relay`` (from
        the relay's process when it ran in one)."""
        if self._child_summary is not None:
            return self._child_summary
        return self._own_summary()["network"]

    def _own_summary(self) -> dict[str, dict[str, object]]:
        out = self.core.net.summary()
        out["relay"] = {
            "frames_in": self.core.frames_in,
            "frames_out": self.frames_out,
            "send_retries": self.send_retries,
            "sched": self.sched,
            "late_ms": _ms(self.late),
            "kept": (self.late.quantile(0.99) or 0.0) <= self.kept_bound_s,
            "kept_bound_ms": 1e3 * self.kept_bound_s,
            "intake_ms": _ms(self.intake),
            "send_ms": _ms(self.send_time),
            "wake_ms": _ms(self.wake),
            "cpu_s": self.cpu_s,
            "error": None if self.error is None else str(self.error),
        }
        return {"network": out}


def _plain(value: Any) -> Any:
    """JSON for the numpy scalars a summary may hold."""
    item = getattr(value, "item", None)
    if callable(item):
        return item()
    raise TypeError(f"{type(value).__name__} is not JSON")


def _ms(sk: QuantileSketch) -> dict[str, float]:
    return {
        "p50": 1e3 * (sk.quantile(0.5) or 0.0),
        "p99": 1e3 * (sk.quantile(0.99) or 0.0),
        "max": 1e3 * (sk.max or 0.0),
    }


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
        ts_s=scn.ts_s,
    )


def relayed(bus: Any, role: str, codec: Codec, out_dir: Path) -> RelayedBus:
    """``bus`` of the node ``role`` (vcu, gateway, plant) sending through the run's relay."""
    node = {"vcu": "VCU", "gateway": "GW", "plant": "SBW"}[role]
    direct = frozenset(
        int(m.frame_id) for m in codec.database.messages if m.name.startswith("CLK_")
    )
    return RelayedBus(bus, relay_address(out_dir), node, direct)
