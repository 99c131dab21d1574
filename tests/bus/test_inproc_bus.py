"""The in-process ``virtual`` bus: delivery filters, one copy per frame, one total order."""

from __future__ import annotations

import threading
from collections.abc import Iterator

import can
import pytest

from hilbench.bus import Codec, VcuTargetAngle, open_bus
from hilbench.bus.inproc import InProcessBus, exact_ids


@pytest.fixture
def buses() -> Iterator[list[InProcessBus]]:
    opened: list[InProcessBus] = []
    yield opened
    for b in opened:
        b.shutdown()


def _open(buses: list[InProcessBus], channel: str, **kw: object) -> InProcessBus:
    bus = open_bus("virtual", channel, **kw)
    assert isinstance(bus, InProcessBus)
    buses.append(bus)
    return bus


def _frame(i: int, data: bytes = b"\x01") -> can.Message:
    return can.Message(arbitration_id=i, is_extended_id=False, data=data)


def test_filters_apply_at_delivery(buses: list[InProcessBus]) -> None:
    """A filtered-out frame never reaches the reader's queue (what it receives:
    tests/bus/test_backends.py)."""
    tx, rx = _open(buses, "hilbench-test-filt"), _open(buses, "hilbench-test-filt")
    rx.set_filters([{"can_id": 0x100, "can_mask": 0x7FF, "extended": False}])
    for i in (0x100, 0x101, 0x100):
        tx.send(_frame(i))
    assert rx._queue.qsize() == 2  # the 0x101 frame never reached its queue


def test_only_exact_filters_are_delivered_by_id() -> None:
    assert exact_ids([{"can_id": 0x100, "can_mask": 0x700}]) is None
    assert exact_ids([{"can_id": 0x5, "can_mask": 0x7FF, "extended": False}]) == frozenset(
        {(5, False)}
    )


def test_one_copy_per_frame_stamped_and_independent_of_the_sender(
    buses: list[InProcessBus],
) -> None:
    tx, a, b = (_open(buses, "hilbench-test-copy") for _ in range(3))
    sent = Codec().encode(VcuTargetAngle(3, 0.02, 1.0))
    tx.send(sent)
    sent.data[0] ^= 0xFF  # the sender reuses its object: receivers must not see it
    ra, rb = a.recv(0.1), b.recv(0.1)
    assert ra is not None and rb is not None
    assert ra is rb and ra is not sent  # one copy, shared by the receivers
    assert ra.is_fd and ra.bitrate_switch and ra.is_rx and ra.channel == "hilbench-test-copy"
    assert bytes(ra.data) != bytes(sent.data) and ra.timestamp > 0


def test_one_total_order_for_concurrent_senders(buses: list[InProcessBus]) -> None:
    senders = [_open(buses, "hilbench-test-order") for _ in range(3)]
    readers = [_open(buses, "hilbench-test-order") for _ in range(2)]
    n = 300

    def blast(bus: InProcessBus, base: int) -> None:
        for k in range(n):
            bus.send(_frame(base, k.to_bytes(2, "little")))

    threads = [threading.Thread(target=blast, args=(s, 0x100 + i)) for i, s in enumerate(senders)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    seen = []
    for r in readers:
        frames = []
        while (m := r.recv(0.0)) is not None:
            frames.append((m.arbitration_id, bytes(m.data)))
        seen.append(frames)
    assert len(seen[0]) == 3 * n and seen[0] == seen[1]


def test_closed_bus_refuses_and_leaves_the_channel(buses: list[InProcessBus]) -> None:
    a, b = _open(buses, "hilbench-test-close"), _open(buses, "hilbench-test-close")
    b.shutdown()
    a.send(_frame(1))  # nobody listening: no error
    with pytest.raises(can.CanOperationError):
        b.send(_frame(1))
    with pytest.raises(can.CanOperationError):
        b.recv(0.0)


def test_a_tap_sees_the_readers_order_in_the_senders_thread(buses: list[InProcessBus]) -> None:
    """A tap gets every accepted frame synchronously (in the sending thread, nothing queued),
    in the order the queued readers get them, filters applied; None queues again."""
    senders = [_open(buses, "hilbench-test-tap") for _ in range(3)]
    reader = _open(buses, "hilbench-test-tap")
    tap_bus = _open(buses, "hilbench-test-tap")
    tap_bus.set_filters(
        [{"can_id": 0x100 + i, "can_mask": 0x7FF, "extended": False} for i in range(3)]
    )
    tapped: list[tuple[int, bytes]] = []
    threads_seen: set[str] = set()

    def tap(m: can.Message) -> None:
        threads_seen.add(threading.current_thread().name)
        tapped.append((m.arbitration_id, bytes(m.data)))

    tap_bus.set_tap(tap)
    n = 200

    def blast(bus: InProcessBus, base: int) -> None:
        for k in range(n):
            bus.send(_frame(base, k.to_bytes(2, "little")))
        bus.send(_frame(0x200))  # filtered out of the tap

    threads = [
        threading.Thread(target=blast, args=(s, 0x100 + i), name=f"sender-{i}")
        for i, s in enumerate(senders)
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    queued = []
    while (m := reader.recv(0.0)) is not None:
        if m.arbitration_id != 0x200:
            queued.append((m.arbitration_id, bytes(m.data)))
    assert len(tapped) == 3 * n and tapped == queued
    assert threads_seen == {"sender-0", "sender-1", "sender-2"}
    assert tap_bus._queue.qsize() == 0
    tap_bus.set_tap(None)
    senders[0].send(_frame(0x100))
    assert tap_bus.recv(0.1) is not None and len(tapped) == 3 * n
