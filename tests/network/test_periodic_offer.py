"""The periodic restbus goes onto the medium in batches (BusMedium.submit_quiet_many): the
same bus as one submit per frame, and a sender named after a bench node keeps its own queue."""

from __future__ import annotations

from hilbench.core.network import BenchNetwork
from hilbench.network.medium import BusMedium
from hilbench.network.periodic import PeriodicMessage, PeriodicSource
from hilbench.network.types import WireFrame


def _source(senders: list[str]) -> PeriodicSource:
    msgs = [
        PeriodicMessage(
            WireFrame(0.0, s, 0x100 + 7 * i, bytes([i] * (1 + i % 8))), 0.002 + 0.0005 * i, 1e-4 * i
        )
        for i, s in enumerate(senders)
    ]
    return PeriodicSource("test", msgs, 0.5)


def _by_hand(senders: list[str], t_end: float) -> BusMedium:
    """The reference: one :meth:`BusMedium.submit_quiet` per frame, senders renamed by hand."""
    medium = BusMedium(500_000)
    src = _source(senders)
    renamed: dict[str, WireFrame] = {}
    for t, template in src.timed_until(t_end):
        fr = template
        if template.sender in ("VCU", "GW", "SBW"):
            key = f"{template.arbitration_id}"
            if key not in renamed:
                renamed[key] = WireFrame(
                    0.0, f"restbus:{template.sender}", template.arbitration_id, template.data
                )
            fr = renamed[key]
        medium.submit_quiet(fr, max(t, medium.now))
    medium.deliveries_until(t_end + 1.0)
    return medium


def test_batched_offer_equals_one_submit_per_frame() -> None:
    senders = ["ECU1", "SBW", "ECU2", "GW", "ECU1", "VCU", "ECU3", "SBW"]
    t_end = 0.5
    net = BenchNetwork(BusMedium(500_000), {}, [_source(senders)])
    net.offer_until(t_end)
    net.medium.deliveries_until(t_end + 1.0)
    ref = _by_hand(senders, t_end)
    got, want = net.medium, ref
    assert got.counters == want.counters
    assert got.counters.frames > 1000 and got.counters.arbitration_waits > 0
    assert got.quiet_latency.bins == want.quiet_latency.bins
    assert got.quiet_latency.max_s == want.quiet_latency.max_s
    # a restbus sender named like a bench node is a node of its own on the medium
    assert {"restbus:SBW", "restbus:GW", "restbus:VCU"} <= set(got.tec)
    assert not {"SBW", "GW", "VCU"} & set(got.tec)


def test_full_queues_drop_and_count_in_a_batch() -> None:
    medium = BusMedium(500_000, max_queue=2)
    frame = WireFrame(0.0, "ECU", 0x200, bytes(8))
    dropped = medium.submit_quiet_many([(0.0, frame)] * 5)
    assert dropped == 3 and medium.counters.queue_drops == 3
    medium.deliveries_until(1.0)
    assert medium.quiet_frames == 2
