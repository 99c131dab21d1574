"""The relay of a realtime timed bench in wall time (hilbench.nodes.relay): a node's frames
reach the host bus no sooner than the modelled bus delivers them, the clock frames go direct
and start the relay's clock, closing delivers what is queued, and a relay that falls behind
or is gone fails the node's send with one line naming it."""

from __future__ import annotations

import time
from pathlib import Path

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
