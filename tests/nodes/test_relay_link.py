"""The relay of a realtime timed bench in wall time (hilbench.nodes.relay): a node's frames
reach the host bus no sooner than the modelled bus delivers them, the clock frames go direct
and start the relay's clock, closing delivers what is queued, and a relay that falls behind
or is gone fails the node's send with one line naming it."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import can
import pytest

from hilbench.bus.codec import Codec
from hilbench.core.relay import relay_core
from hilbench.network.framelen import wire_time
from hilbench.network.types import WireFrame
from hilbench.nodes.relay import BusRelay, RelayBehindError, RelayedBus, relay_address, relayed
from hilbench.scenario import load_scenario
from tests.helpers import PAPER


class _Host:
    """A host bus that records when each frame was sent (and can be slow)."""

    def __init__(self, delay_s: float = 0.0) -> None:
        self.sent: list[tuple[float, can.Message]] = []
        self.delay_s = delay_s
        self.closed = False

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        if self.delay_s:
            time.sleep(self.delay_s)
        self.sent.append((time.time(), msg))

    def shutdown(self) -> None:
        self.closed = True


def _relay(tmp_path: Path, host: _Host, load: float = 0.0, limit: float = 60.0) -> BusRelay:
    bus: dict[str, object] = {"timing": {"bitrate": 125_000, "data_bitrate": 125_000}}
    if load:
        bus["restbus"] = [{"kind": "load", "load": load}]
    scn = load_scenario(PAPER, overrides={"bus": bus, "clock": {"mode": "realtime"}})
    core = relay_core(scn, Codec(), PAPER.parent)
    return BusRelay(core, host, relay_address(tmp_path), behind_limit_s=limit)


def _wait(cond: object, limit_s: float = 30.0) -> None:
    end = time.monotonic() + limit_s
    while not cond():  # type: ignore[operator]
        assert time.monotonic() < end, "condition not met"
        time.sleep(0.01)


def test_frames_come_out_after_their_wire_time_and_clock_frames_go_direct(
    tmp_path: Path,
) -> None:
    host, inner = _Host(), _Host()
    relay = _relay(tmp_path, host)
    relay.start()
    codec = Codec()
    node = relayed(inner, "plant", codec, tmp_path)
    assert isinstance(node, RelayedBus)
    try:
        start = can.Message(
            is_extended_id=False, arbitration_id=codec.frame_id("CLK_Tick"), data=bytes(6)
        )
        node.send(start)
        assert [m.arbitration_id for _, m in inner.sent] == [start.arbitration_id]
        _wait(lambda: relay.started)
        stamp = can.Message(
            is_extended_id=False, arbitration_id=codec.frame_id("VEH_Stamp"), data=bytes(range(8))
        )
        t_sent = time.time()
        for _ in range(20):  # a burst: each waits for the one before on the wire
            node.send(stamp)
        _wait(lambda: len(host.sent) == 20)
    finally:
        relay.close()
    assert len(inner.sent) == 1  # the state frames went to the relay, not the host bus
    one = wire_time(WireFrame(0.0, "SBW", stamp.arbitration_id, bytes(stamp.data)), 125_000)
    assert one > 8e-4
    times = [t for t, _ in host.sent]
    assert times[0] - t_sent >= one * 0.9
    # the twentieth leaves after twenty frame times: the bus holds them, not the host
    assert times[-1] - t_sent >= 19 * one
    assert all(bytes(m.data) == bytes(range(8)) for _, m in host.sent)
    s = relay.summary()
    assert s["frames"] == 20 and s["relay"]["frames_in"] == 20  # type: ignore[index]
    assert host.closed


def test_a_relay_that_falls_behind_fails_and_the_node_send_names_it(tmp_path: Path) -> None:
    # a host bus that takes 5 ms a frame under a 60 % restbus of ~1 ms frames
    host, inner = _Host(delay_s=0.005), _Host()
    relay = _relay(tmp_path, host, load=0.6, limit=0.2)
    relay.start()
    node = relayed(inner, "vcu", Codec(), tmp_path)
    tick = can.Message(
        is_extended_id=False, arbitration_id=Codec().frame_id("CLK_Tick"), data=bytes(6)
    )
    node.send(tick)
    _wait(lambda: relay.error is not None)
    assert isinstance(relay.error, RelayBehindError)
    assert "bus.stall_s" in str(relay.error) and "clock.dilation" in str(relay.error)
    cmd = can.Message(is_extended_id=False, arbitration_id=0xA0, is_fd=True, data=bytes(12))
    with pytest.raises(can.CanOperationError, match=r"bus-timing relay .* is gone"):
        for _ in range(100):  # the relay's end closes the link; a send then fails
            node.send(cmd)
            time.sleep(0.01)
    relay.close()
    assert relay.summary()["relay"]["error"] is not None  # type: ignore[index]


def test_a_node_without_its_relay_fails_its_first_send(tmp_path: Path) -> None:
    node = relayed(_Host(), "gateway", Codec(), tmp_path / "no-relay-here")
    with pytest.raises(can.CanOperationError, match="bus-timing relay"):
        node.send(
            can.Message(is_extended_id=False, arbitration_id=0xA1, is_fd=True, data=bytes(12))
        )


def test_a_record_read_late_joins_the_bus_at_its_send_time_in_send_order(
    tmp_path: Path,
) -> None:
    # Two nodes send before the relay reads anything (its thread not started yet: as a
    # relay the host does not schedule): the plant's START, a VCU frame, then the plant's
    # state frame and the VCU's command.  Read 0.3 s late, each still joins its queue at its
    # own send time, in send order (read at once, the command would win arbitration over
    # both): its modelled latency is the bus's, the host's lateness is the relay's own
    # figure (intake_ms, late_ms), not the network's.
    host, plant_inner, vcu_inner = _Host(), _Host(), _Host()
    relay = _relay(tmp_path, host)
    codec = Codec()
    plant = relayed(plant_inner, "plant", codec, tmp_path)
    vcu = relayed(vcu_inner, "vcu", codec, tmp_path)
    start = can.Message(
        is_extended_id=False, arbitration_id=codec.frame_id("CLK_Tick"), data=bytes(6)
    )
    state = can.Message(
        is_extended_id=False, arbitration_id=codec.frame_id("VEH_Stamp"), data=bytes(8)
    )
    cmd = can.Message(
        is_extended_id=False,
        arbitration_id=codec.frame_id("VCU_TargetAngle"),
        is_fd=True,
        data=bytes(12),
    )
    try:
        t0 = time.time()
        plant.send(start)
        vcu.send(can.Message(arbitration_id=0x7F0, is_extended_id=False, data=b"\x01"))
        time.sleep(0.005)  # 0x7F0 (0.4 ms on the wire) is over: the bus is idle again
        plant.send(state)  # on the wire at once ...
        vcu.send(cmd)  # ... so the command, whose identifier is lower, waits for it
        time.sleep(0.3)
        relay.start()
        _wait(lambda: len(host.sent) == 3)
    finally:
        relay.close()
    s: dict[str, Any] = relay.summary()
    lat: dict[str, dict[str, float]] = s["latency_ms"]
    # each frame's latency is its wire time and the frames ahead of it, far below 0.3 s
    assert all(v["max"] < 20.0 for v in lat.values()), lat
    ids = [m.arbitration_id for _, m in host.sent]
    assert ids == [0x7F0, state.arbitration_id, cmd.arbitration_id]  # send order
    intake, late = s["relay"]["intake_ms"], s["relay"]["late_ms"]
    assert intake["max"] >= 290.0 and late["max"] >= 250.0, (intake, late)
    # far beyond a quarter of a sample period (Ts 20 ms): the run says it did not keep the bus
    assert s["relay"]["kept"] is False and s["relay"]["kept_bound_ms"] == pytest.approx(5.0)
    # the delivery times are on the plant's clock: bench time 0 is its START's send
    assert host.sent[0][0] - t0 >= 0.3


def test_a_relay_that_has_not_read_for_a_while_does_not_hold_the_node(tmp_path: Path) -> None:
    # a relay the host has not scheduled: its socket accepts nothing and reads nothing.  The
    # kernel's default buffer holds 278 records before a send waits; the node's link holds
    # thousands, so the node is not held by the relay (it falls behind on its own account)
    import socket
    import threading

    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    listener.bind(relay_address(tmp_path))
    listener.listen(4)
    node = relayed(_Host(), "plant", Codec(), tmp_path)
    state = can.Message(is_extended_id=False, arbitration_id=0x120, data=bytes(8))
    done = threading.Event()

    def send_many() -> None:
        for _ in range(3000):
            node.send(state)
        done.set()

    sender = threading.Thread(target=send_many, daemon=True)
    sender.start()
    try:
        assert done.wait(60.0), "the node's sends waited for a relay that does not read"
    finally:
        listener.close()
        node.shutdown()


class _PipeHost:
    """A host bus the relay's own process can send on: each frame's identifier and data down
    a socket pair, read here."""

    def __init__(self) -> None:
        import socket

        self.ours, self.theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_DGRAM)

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self.theirs.send(msg.arbitration_id.to_bytes(4, "little") + bytes(msg.data))

    def received(self, n: int) -> list[bytes]:
        self.ours.settimeout(30.0)
        return [self.ours.recv(128) for _ in range(n)]

    def shutdown(self) -> None:
        self.theirs.close()


def test_the_relay_in_its_own_process_delivers_and_hands_back_its_figures(
    tmp_path: Path,
) -> None:
    host, inner = _PipeHost(), _Host()
    relay = _relay(tmp_path, host)  # type: ignore[arg-type]
    relay.start(own_process=True)
    codec = Codec()
    node = relayed(inner, "plant", codec, tmp_path)
    try:
        node.send(
            can.Message(
                is_extended_id=False, arbitration_id=codec.frame_id("CLK_Tick"), data=bytes(6)
            )
        )
        stamp = can.Message(
            is_extended_id=False, arbitration_id=codec.frame_id("VEH_Stamp"), data=bytes(range(8))
        )
        for _ in range(20):
            node.send(stamp)
        got = host.received(20)
    finally:
        node.shutdown()
        relay.close()
    assert got == [stamp.arbitration_id.to_bytes(4, "little") + bytes(range(8))] * 20
    s: dict[str, Any] = relay.summary()  # the child's figures, back in this process
    assert s["frames"] == 20 and s["relay"]["frames_in"] == 20 and s["relay"]["frames_out"] == 20
    assert s["relay"]["error"] is None and relay.error is None
    assert s["relay"]["cpu_s"] > 0.0


def test_the_relay_process_that_falls_behind_fails_and_says_why(tmp_path: Path) -> None:
    class _SlowPipe(_PipeHost):
        def send(self, msg: can.Message, timeout: float | None = None) -> None:
            time.sleep(0.005)
            super().send(msg, timeout)

    host = _SlowPipe()
    relay = _relay(tmp_path, host, load=0.6, limit=0.2)  # type: ignore[arg-type]
    relay.start(own_process=True)
    node = relayed(_Host(), "vcu", Codec(), tmp_path)
    node.send(
        can.Message(is_extended_id=False, arbitration_id=Codec().frame_id("CLK_Tick"), data=b"")
    )
    cmd = can.Message(is_extended_id=False, arbitration_id=0xA0, is_fd=True, data=bytes(12))
    with pytest.raises(can.CanOperationError, match=r"bus-timing relay .* is gone"):
        for _ in range(1000):  # the relay process's end closes the link; a send then fails
            node.send(cmd)
            time.sleep(0.01)
    relay.close()
    assert isinstance(relay.error, RuntimeError) and "bus.stall_s" in str(relay.error)
    assert "bus.stall_s" in str(relay.summary()["relay"]["error"])  # type: ignore[index]
