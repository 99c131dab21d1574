"""The realtime bench's timed bus as a pure component (hilbench.core.relay): the nodes' frames
come out at the medium's delivery times, once each, in bus order, with the restbus between
them; the same inputs give the same outputs; a finished relay empties and goes idle."""

from __future__ import annotations

import can

from hilbench.bus.codec import Codec
from hilbench.core.relay import RelayCore, relay_core
from hilbench.network.medium import BusMedium
from hilbench.network.types import WireFrame
from hilbench.scenario import load_scenario
from tests.helpers import PAPER


def _core(load: float = 0.0, ber: float = 0.0, seed: int = 3) -> RelayCore:
    bus: dict[str, object] = {"timing": {"bit_error_rate": ber}}
    if load:
        bus["restbus"] = [{"kind": "load", "load": load}]
    scn = load_scenario(PAPER, overrides={"bus": bus, "seed": seed})
    return relay_core(scn, Codec(), PAPER.parent)


def _msg(ident: int, n: int = 8, fill: int = 0x55, fd: bool = False) -> can.Message:
    return can.Message(
        arbitration_id=ident,
        is_extended_id=False,
        is_fd=fd,
        bitrate_switch=fd,
        data=bytes([fill] * n),
    )


def _drive(
    core: RelayCore, inputs: list[tuple[float, can.Message, str]], t_end: float, dt: float
) -> list[tuple[float, int, bytes]]:
    """Step the core on a time grid of ``dt`` as a relay would: inputs at their times, then
    everything due."""
    out: list[tuple[float, int, bytes]] = []
    todo = sorted(inputs, key=lambda x: x[0])
    t = 0.0
    while t <= t_end:
        while todo and todo[0][0] <= t:
            t_in, msg, node = todo.pop(0)
            core.submit(t_in, msg, node)
        for t_del, msg in core.take_due(t):
            assert t_del <= t + 1e-12
            out.append((t_del, msg.arbitration_id, bytes(msg.data)))
        t += dt
    return out


def test_each_frame_comes_out_once_at_its_delivery_time() -> None:
    core = _core()
    # VEH_Stamp (0x120) and VCU_TargetAngle (0xA0, FD 12 bytes) at the same instant from
    # different senders: the lower identifier wins, the other waits for the end of the first
    inputs = [(0.010, _msg(0x120), "SBW"), (0.010, _msg(0xA0, 12, fd=True), "VCU")]
    out = _drive(core, inputs, 0.05, 1e-4)
    assert [ident for _, ident, _ in out] == [0xA0, 0x120]
    medium = BusMedium(500_000, 2_000_000)
    frames = [
        WireFrame(0.010, "VCU", 0xA0, bytes([0x55] * 12), is_fd=True, brs=True),
        WireFrame(0.010, "SBW", 0x120, bytes([0x55] * 8)),
    ]
    for f in frames:
        medium.submit(f)
    want = [(d.t_delivered, d.frame.arbitration_id) for d in medium.deliveries_until(1.0)]
    assert [(round(t, 9), i) for t, i, _ in out] == [(round(t, 9), i) for t, i in want]
    assert out[0][0] > 0.010  # wire time: nothing arrives at once
    lat = core.net.summary()["latency_ms"]
    assert isinstance(lat, dict) and set(lat) >= {"VCU_TargetAngle", "VEH_Stamp"}


def test_the_senders_queue_is_its_dbc_transmitter_and_a_foreign_id_goes_under_its_id() -> None:
    core = _core()
    # two frames of one DBC transmitter (SBW) queue behind each other even when the node
    # that handed them differs; a foreign identifier keeps the node's own queue
    core.submit(0.0, _msg(0x121), "VCU")
    core.submit(0.0, _msg(0x120), "SBW")
    core.submit(0.0, _msg(0x7FF), "GW")
    queues = core.medium._queues
    assert set(queues) == {"SBW", "GW"}
    core.take_due(0.01)
    lat = core.net.summary()["latency_ms"]
    assert isinstance(lat, dict) and "0x7FF" in lat and "VEH_Position" in lat


def test_the_restbus_goes_out_between_the_bench_frames_with_its_own_bytes() -> None:
    core = _core(load=0.5)
    inputs = [(0.001 * k, _msg(0x120, fill=k % 256), "SBW") for k in range(1, 400)]
    out = _drive(core, inputs, 0.5, 2e-4)
    bench = [o for o in out if o[1] == 0x120]
    rest = [o for o in out if o[1] != 0x120]
    assert len(bench) == 399
    assert [o[2][0] for o in bench] == [k % 256 for k in range(1, 400)]  # FIFO, real bytes
    assert len(rest) > 100
    times = [o[0] for o in out]
    assert times == sorted(times)  # bus order is time order
    summary = core.net.summary()
    assert summary["restbus_frames"] == len(rest)
    load = summary["load"]
    assert isinstance(load, dict) and 0.45 < float(load["mean"]) < 0.75


def test_same_inputs_same_outputs_with_bit_errors() -> None:
    inputs = [(0.002 * k, _msg(0xA0 + (k % 3), fill=k % 256), "VCU") for k in range(200)]
    a = _drive(_core(load=0.4, ber=1e-4), inputs, 0.5, 3e-4)
    b = _drive(_core(load=0.4, ber=1e-4), inputs, 0.5, 3e-4)
    c = _drive(_core(load=0.4, ber=1e-4, seed=4), inputs, 0.5, 3e-4)
    assert a == b
    assert a != c


def test_a_finished_relay_stops_the_restbus_and_empties() -> None:
    core = _core(load=0.6)
    for k in range(50):
        core.submit(0.0, _msg(0x120, fill=k), "SBW")  # a backlog of 50 frames
    out = core.take_due(0.001)
    core.finish()
    assert not core.idle()
    t = 0.001
    while not core.idle():
        nxt = core.next_due()
        assert nxt is not None and nxt >= t - 1e-12
        t = max(t, nxt) + 1e-9  # a start of frame is decided once time has passed it
        out += core.take_due(t)
        assert t < 1.0
    assert [m.data[0] for _, m in out if m.arbitration_id == 0x120] == list(range(50))
    assert core.next_due() is None
    c = core.net.summary()
    assert c["frames"] == core.frames_in + int(c["restbus_frames"]) == len(out)  # type: ignore[call-overload]
    assert core.take_due(t + 1.0) == []  # no restbus after the end
