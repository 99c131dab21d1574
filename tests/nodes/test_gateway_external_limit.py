"""The gateway's limit on an external VCU (``bus.external_timeout_s``) measures the VCU.

In lockstep the gateway waits for the external VCU's CLK_Ack_VCU of tick k.  That wait used to
start at the gateway's own acknowledgement of tick k-1, so the plant's period in between (its
first one loads the compiled kernels: seconds in the VM) counted against the VCU: in CI the
run failed "no CLK_Ack_VCU for tick 1 from the external VCU within 5 s" with a VCU that had
not yet seen tick 1.  The limit now runs from the plant's CLK_Tick SAMPLE k.

The gateway node runs in a thread on a virtual bus; the test plays plant and external VCU.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator

import can
import pytest

from hilbench.bus import Codec, open_bus
from hilbench.bus.messages import ClockAck, ClockTick, NodeId, TickPhase
from hilbench.errors import NodeError
from hilbench.nodes.gateway import GatewayNode
from hilbench.scenario import load_scenario
from tests.helpers import PAPER

LIMIT_S = 0.5
CHANNEL = "hilbench-test-gw-external"


class _Peers:
    """Plant and external VCU on one bus handle (the test's side)."""

    def __init__(self, bus: can.BusABC) -> None:
        self.bus = bus
        self.codec = Codec()

    def send(self, msg: ClockTick | ClockAck) -> None:
        self.bus.send(self.codec.encode(msg))

    def gateway_ack(self, tick: int, phase: TickPhase = TickPhase.SAMPLE) -> None:
        """Wait (bounded: the test's, not the product's) for the gateway's CLK_Ack_GW."""
        end = time.monotonic() + 30.0
        while time.monotonic() < end:
            frame = self.bus.recv(0.1)
            if frame is None:
                continue
            msg = self.codec.decode(frame)
            if isinstance(msg, ClockAck) and msg.node == NodeId.GW and msg.tick == tick:
                assert msg.phase == phase
                return
        raise AssertionError(f"no CLK_Ack_GW {tick} from the gateway")


@pytest.fixture
def bench() -> Iterator[tuple[_Peers, GatewayNode, dict[str, BaseException]]]:
    scn = load_scenario(
        PAPER, overrides={"bus.external": ["vcu"], "bus.external_timeout_s": LIMIT_S}
    )
    gw_bus, peer_bus = open_bus("virtual", CHANNEL), open_bus("virtual", CHANNEL)
    node = GatewayNode(scn, gw_bus)
    errors: dict[str, BaseException] = {}

    def run() -> None:
        try:
            node.run_lockstep()
        except BaseException as exc:  # reported by the test
            errors["gateway"] = exc

    th = threading.Thread(target=run, daemon=True)
    th.start()
    peers = _Peers(peer_bus)
    peers.send(ClockAck(node=NodeId.VCU, tick=0, phase=TickPhase.START))
    peers.gateway_ack(0, TickPhase.START)
    try:
        yield peers, node, errors
    finally:
        node.stop_event.set()
        th.join(10)
        gw_bus.shutdown()
        peer_bus.shutdown()


def _turn(peers: _Peers, k: int) -> None:
    peers.send(ClockTick(tick=k, phase=TickPhase.SAMPLE))
    peers.send(ClockAck(node=NodeId.VCU, tick=k))
    peers.gateway_ack(k)


def test_a_slow_plant_period_does_not_count_against_the_external_vcu(
    bench: tuple[_Peers, GatewayNode, dict[str, BaseException]],
) -> None:
    peers, _node, errors = bench
    _turn(peers, 0)
    time.sleep(3 * LIMIT_S)  # the plant's first period: longer than the VCU's limit
    _turn(peers, 1)  # the VCU answers at once once the tick is out
    _turn(peers, 2)
    assert errors == {}


def test_an_external_vcu_silent_after_the_tick_still_fails_by_name(
    bench: tuple[_Peers, GatewayNode, dict[str, BaseException]],
) -> None:
    peers, _node, errors = bench
    _turn(peers, 0)
    peers.send(ClockTick(tick=1, phase=TickPhase.SAMPLE))
    end = time.monotonic() + 30.0
    while "gateway" not in errors and time.monotonic() < end:
        time.sleep(0.05)
    err = errors.get("gateway")
    assert isinstance(err, NodeError), err
    assert f"no CLK_Ack_VCU for tick 1 from the external VCU within {LIMIT_S:g} s" in str(err)
    assert "bus.external_timeout_s" in str(err)
