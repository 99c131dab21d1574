"""The bus behaviour every backend must have, written once (tests/bus/test_backends.py runs it
on virtual, udp-netns and socketcan).

Each check opens its own buses through ``open_bus(interface, channel)`` and raises
AssertionError on a difference.  ``python -m tests.bus.backend_checks CHECK INTERFACE CHANNEL``
runs one check in a fresh process (the udp-netns backend only opens inside a private network
namespace: the test starts this under ``ip netns exec``).
"""

from __future__ import annotations

import sys
import time
import traceback
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import can

from hilbench.bus import ClockAck, ClockTick, Codec, NodeId, TickPhase, VcuTargetAngle, open_bus
from hilbench.bus.messages import E2EMessage
from hilbench.errors import BusError

#: Where the backends differ (python-can's udp_multicast loops every datagram back to the
#: sender's own socket and refuses ``receive_own_messages``): the checks hold them to it.
HEARS_OWN_FRAMES = {"virtual": False, "socketcan": False, "udp-netns": True}

#: how long a receiver waits for a frame that must come, and for one that must not (s)
WAIT_S = 2.0
QUIET_S = 0.1


def _frame(arb: int, data: bytes = b"\x01") -> can.Message:
    return can.Message(arbitration_id=arb, is_extended_id=False, data=data)


@contextmanager
def _buses(interface: str, channel: str, n: int, **kw: object) -> Iterator[list[can.BusABC]]:
    opened = [open_bus(interface, channel, **kw) for _ in range(n)]
    try:
        yield opened
    finally:
        for bus in opened:
            bus.shutdown()


def _recv(bus: can.BusABC) -> can.Message:
    msg = bus.recv(WAIT_S)
    assert msg is not None, "a frame that was sent did not arrive"
    return msg


def round_trip_classic_and_fd(interface: str, channel: str) -> None:
    """A classic frame and a CAN FD frame (bit-rate switch) arrive as sent, not echoed back."""
    with _buses(interface, channel, 2) as (tx, rx):
        fd = Codec().encode(VcuTargetAngle(3, 0.02, 1.0))
        tx.send(_frame(0x123, b"\x01\x02"))
        tx.send(fd)
        r1, r2 = _recv(rx), _recv(rx)
        assert (r1.arbitration_id, bytes(r1.data), r1.is_fd) == (0x123, b"\x01\x02", False)
        assert (r2.arbitration_id, bytes(r2.data)) == (fd.arbitration_id, bytes(fd.data))
        assert r2.is_fd and r2.bitrate_switch and not r2.is_extended_id
        if HEARS_OWN_FRAMES[interface]:
            assert [bytes(_recv(tx).data) for _ in range(2)] == [b"\x01\x02", bytes(fd.data)]
        assert tx.recv(QUIET_S) is None  # no (other) own echo by default


def own_messages_when_asked(interface: str, channel: str) -> None:
    """``receive_own_messages=True``: the sender gets its own frame back, marked not received
    (udp-netns refuses the option with a BusError: it hears its own frames anyway)."""
    if HEARS_OWN_FRAMES[interface]:
        try:
            open_bus(interface, channel, receive_own_messages=True).shutdown()
        except BusError as exc:
            assert "own messages" in str(exc), exc
            return
        raise AssertionError("receive_own_messages=True opened")
    with _buses(interface, channel, 1, receive_own_messages=True) as (a,):
        a.send(_frame(0x10))
        echo = _recv(a)
        assert echo.arbitration_id == 0x10 and not echo.is_rx


def separate_channels(interface: str, channel: str) -> None:
    """A bus on another channel hears nothing of this one."""
    other_channel = "vcan1" if channel == "vcan0" else f"{channel}-other"
    with _buses(interface, channel, 1) as (tx,), _buses(interface, other_channel, 1) as (other,):
        tx.send(_frame(0x20))
        assert other.recv(QUIET_S) is None


def order_is_kept(interface: str, channel: str) -> None:
    """Frames from one sender arrive in the order sent, each once, at every receiver."""
    n = 200
    with _buses(interface, channel, 3) as (tx, a, b):
        for k in range(n):
            tx.send(_frame(0x100 + k % 3, k.to_bytes(2, "little")))
        for rx in (a, b):
            got = [_recv(rx) for _ in range(n)]
            assert [int.from_bytes(m.data, "little") for m in got] == list(range(n))
            assert [m.arbitration_id for m in got] == [0x100 + k % 3 for k in range(n)]
            assert rx.recv(QUIET_S) is None


def filters_pass_exact_ids_and_masks(interface: str, channel: str) -> None:
    """An exact-ID filter passes that ID alone; a mask filter follows python-can's rule
    (``id & mask == can_id & mask``); ``None`` passes everything again."""
    with _buses(interface, channel, 3) as (tx, exact, masked):
        exact.set_filters([{"can_id": 0x100, "can_mask": 0x7FF, "extended": False}])
        masked.set_filters([{"can_id": 0x100, "can_mask": 0x700}])  # 0x100..0x1FF
        for arb in (0x100, 0x101, 0x0FF, 0x1AB, 0x200, 0x100):
            tx.send(_frame(arb))
        assert [_recv(exact).arbitration_id for _ in range(2)] == [0x100, 0x100]
        assert exact.recv(QUIET_S) is None
        got = [_recv(masked).arbitration_id for _ in range(4)]
        assert got == [0x100, 0x101, 0x1AB, 0x100] and masked.recv(QUIET_S) is None
        exact.set_filters(None)
        tx.send(_frame(0x300))
        assert _recv(exact).arbitration_id == 0x300


def timestamps_are_wall_clock_and_ordered(interface: str, channel: str) -> None:
    """Received frames carry wall-clock stamps (``time.time()`` scale), non-decreasing."""
    with _buses(interface, channel, 2) as (tx, rx):
        t0 = time.time()
        for k in range(20):
            tx.send(_frame(0x30, bytes([k])))
        stamps = [_recv(rx).timestamp for _ in range(20)]
        t1 = time.time()
        assert all(t0 - 1.0 <= s <= t1 + 1.0 for s in stamps), (t0, stamps, t1)
        assert stamps == sorted(stamps)


def lockstep_tick_handshake(interface: str, channel: str) -> None:
    """The lockstep protocol's frames over the bus: the clock sends CLK_Tick k, a node answers
    with its CLK_Ack for k and that phase, the clock reads the ack; E2E checks pass both ways."""
    with _buses(interface, channel, 2) as (clock, node):
        clock_codec, node_codec = Codec(), Codec()
        ack_id = clock_codec.frame_id("CLK_Ack_VCU")
        tick_id = clock_codec.frame_id("CLK_Tick")
        # each side listens to the other's frame only, as the nodes do
        clock.set_filters([{"can_id": ack_id, "can_mask": 0x7FF, "extended": False}])
        node.set_filters([{"can_id": tick_id, "can_mask": 0x7FF, "extended": False}])
        phases = [TickPhase.START, TickPhase.SAMPLE, TickPhase.RELEASE, TickPhase.STOP]
        for k, phase in enumerate(phases):
            clock.send(clock_codec.encode(ClockTick(k, phase)))
            tick = node_codec.decode(_recv(node))
            assert isinstance(tick, ClockTick) and (tick.tick, tick.phase) == (k, phase)
            assert tick.e2e is not None and tick.e2e.ok
            node.send(node_codec.encode(ClockAck(NodeId.VCU, tick.tick, tick.phase)))
            ack = clock_codec.decode(_recv(clock))
            assert isinstance(ack, ClockAck) and isinstance(ack, E2EMessage)
            assert (ack.node, ack.tick, ack.phase) == (NodeId.VCU, k, phase)
            assert ack.e2e is not None and ack.e2e.ok


CHECKS: dict[str, Callable[[str, str], None]] = {
    f.__name__: f
    for f in (
        round_trip_classic_and_fd,
        own_messages_when_asked,
        separate_channels,
        order_is_kept,
        filters_pass_exact_ids_and_masks,
        timestamps_are_wall_clock_and_ordered,
        lockstep_tick_handshake,
    )
}


def main(argv: list[str]) -> int:
    check, interface, channel = argv
    try:
        CHECKS[check](interface, channel)
    except Exception:
        traceback.print_exc()
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
