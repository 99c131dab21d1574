"""The bus medium: arbitration, non-preemption, FIFO queues, intermission, load, bit errors."""

from __future__ import annotations

import numpy as np
import pytest

from hilbench.network.framelen import frame_bits
from hilbench.network.medium import BusMedium, Delivery, arbitration_key
from hilbench.network.types import WireFrame

RATE = 500_000
T_BIT = 1 / RATE
DATA = bytes.fromhex("bbaa4b1e63b4d295")  # with 0x271: 111 bits, no stuffing


def _frame(t: float, sender: str, ident: int, **kw: object) -> WireFrame:
    return WireFrame(t_queued=t, sender=sender, arbitration_id=ident, **kw)  # type: ignore[arg-type]


def _bits(f: WireFrame) -> int:
    n, d = frame_bits(f.arbitration_id, f.data, is_extended=f.is_extended, is_remote=f.is_remote)
    return n + d


def _all(m: BusMedium, until: float) -> list[Delivery]:
    return m.deliveries_until(until)


def test_one_frame_on_an_idle_bus_ends_at_its_eof() -> None:
    m = BusMedium(RATE)
    f = _frame(0.001, "a", 0x271, data=DATA)
    m.submit(f)
    (d,) = _all(m, 1.0)
    assert d.t_start == pytest.approx(0.001)
    # 111 bits include the 3 of intermission: the receivers have it 108 bits after SOF
    assert d.t_delivered == pytest.approx(0.001 + 108 * T_BIT)
    assert d.latency_s == pytest.approx(108 * T_BIT)
    assert m.counters.frames == 1 and m.counters.arbitration_waits == 0


def test_lowest_identifier_wins_and_the_loser_counts_a_wait() -> None:
    m = BusMedium(RATE)
    m.submit(_frame(0.0, "b", 0x200, data=DATA))
    m.submit(_frame(0.0, "a", 0x100, data=DATA))
    m.submit(_frame(0.0, "c", 0x300, data=DATA))
    ds = _all(m, 1.0)
    assert [d.frame.arbitration_id for d in ds] == [0x100, 0x200, 0x300]
    # the next SOF waits for the intermission after the previous frame's EOF
    first_bits = _bits(ds[0].frame)
    assert ds[1].t_start == pytest.approx(first_bits * T_BIT)
    assert m.counters.arbitration_waits == 2


def test_arbitration_fields_base_extended_remote() -> None:
    base = _frame(0, "a", 0x123)
    ext = _frame(0, "b", (0x123 << 18) | 0x1, is_extended=True)
    ext0 = _frame(0, "b", 0x123 << 18, is_extended=True)
    remote = _frame(0, "c", 0x123, is_remote=True, dlc=8)
    fd = _frame(0, "d", 0x123, is_fd=True, data=bytes(12))
    assert arbitration_key(base) < arbitration_key(remote) < arbitration_key(ext0)
    assert arbitration_key(ext0) < arbitration_key(ext)
    assert arbitration_key(fd) == arbitration_key(base)  # RRS is dominant like a data RTR
    # an extended frame with a lower 11-bit prefix beats a base frame
    assert arbitration_key(_frame(0, "b", 0x122 << 18 | 0x3FFFF, is_extended=True)) < (
        arbitration_key(base)
    )
    m = BusMedium(RATE)
    for f in (ext0, remote, base):
        m.submit(f)
    assert [d.frame for d in _all(m, 1.0)] == [base, remote, ext0]


def test_non_preemptive_and_fifo_per_sender() -> None:
    m = BusMedium(RATE)
    low = _frame(0.0, "a", 0x700, data=DATA)
    m.submit(low)
    m.submit(_frame(0.0, "a", 0x001, data=DATA))  # behind 0x700 in a's FIFO
    m.submit(_frame(10 * T_BIT, "b", 0x010, data=DATA))  # arrives while 0x700 is on the wire
    m.submit(_frame(10 * T_BIT, "c", 0x020, data=DATA))
    ds = _all(m, 1.0)
    assert [d.frame.arbitration_id for d in ds] == [0x700, 0x001, 0x010, 0x020]
    assert ds[0].t_start == 0.0


def test_stops_at_each_delivery_so_the_caller_can_react() -> None:
    """A gateway's forward queued at the delivery instant makes the next arbitration."""
    m = BusMedium(RATE)
    m.submit(_frame(0.0, "vcu", 0x0A0, data=DATA))
    m.submit(_frame(0.0, "other", 0x600, data=DATA))
    d = m.next_delivery(1.0)
    assert d is not None and d.frame.arbitration_id == 0x0A0
    assert m.now == d.t_delivered
    m.submit(_frame(d.t_delivered, "gw", 0x0A1, data=DATA))
    rest = _all(m, 1.0)
    assert [x.frame.arbitration_id for x in rest] == [0x0A1, 0x600]
    with pytest.raises(ValueError, match="before the medium's time"):
        m.submit(_frame(0.0, "late", 0x1))


def test_arbitration_at_an_instant_waits_for_frames_queued_at_it() -> None:
    m = BusMedium(RATE)
    m.submit(_frame(0.005, "a", 0x300, data=DATA))
    assert m.next_delivery(0.005) is None  # the SOF at 0.005 is not decided yet
    m.submit(_frame(0.005, "b", 0x100, data=DATA))
    assert [d.frame.arbitration_id for d in _all(m, 1.0)] == [0x100, 0x300]


def test_load_windows() -> None:
    m = BusMedium(RATE, window_s=0.01)
    # 20 frames of 111 bits back to back from t = 0: 20 * 222 us = 4.44 ms busy in window 0
    for i in range(20):
        m.submit(_frame(0.0, f"s{i}", 0x271, data=DATA))
    _all(m, 0.025)
    loads = m.drain_windows()
    assert loads == pytest.approx([0.444, 0.0])
    assert m.counters.busy_s == pytest.approx(20 * 111 * T_BIT)
    # a frame across a window edge is split between the windows
    m2 = BusMedium(RATE, window_s=0.001)
    m2.submit(_frame(0.001 - 50 * T_BIT, "a", 0x271, data=DATA))
    _all(m2, 0.003)
    assert m2.drain_windows() == pytest.approx([0.1, 0.122, 0.0])


def test_full_queue_drops_and_counts() -> None:
    m = BusMedium(RATE, max_queue=3)
    results = [m.submit(_frame(0.0, "a", 0x10, data=DATA)) for _ in range(5)]
    assert results == [True, True, True, False, False]
    assert m.counters.queue_drops == 2
    assert len(_all(m, 1.0)) == 3


def _run_with_errors(ber: float, seed: int, n: int = 2000) -> BusMedium:
    m = BusMedium(RATE, bit_error_rate=ber, rng=np.random.default_rng(seed))
    for i in range(n):
        m.submit(_frame(i * 1e-3, "a", 0x271, data=DATA))
    ds = _all(m, n * 1e-3 + 1.0)
    assert len(ds) == n  # every frame gets through in the end
    return m


def test_bit_errors_cost_an_error_frame_and_a_retransmission() -> None:
    ber = 1e-3
    m = _run_with_errors(ber, seed=1)
    p_hit = 1 - (1 - ber) ** 108  # bits before the intermission
    attempts = m.counters.frames + m.counters.error_frames
    rate = m.counters.error_frames / attempts
    sigma = (p_hit * (1 - p_hit) / attempts) ** 0.5
    assert abs(rate - p_hit) < 4 * sigma
    # every error adds bits up to the error + 17 of error frame: busy time beyond the frames
    extra = m.counters.busy_s - m.counters.frames * 111 * T_BIT
    assert 17 * T_BIT * m.counters.error_frames < extra
    assert extra < (108 + 17) * T_BIT * m.counters.error_frames
    # same seed, same run
    again = _run_with_errors(ber, seed=1)
    assert again.counters == m.counters
    # no errors, no draws: a generator given but never used
    rng = np.random.default_rng(5)
    m0 = BusMedium(RATE, rng=rng)
    m0.submit(_frame(0.0, "a", 0x271, data=DATA))
    _all(m0, 1.0)
    assert rng.random() == np.random.default_rng(5).random()


def test_error_counters_passive_and_bus_off() -> None:
    m = BusMedium(RATE, bit_error_rate=0.02, rng=np.random.default_rng(3))
    m.submit(_frame(0.0, "rx", 0x7FF, data=DATA))  # a second node, to receive
    _all(m, 0.01)
    for i in range(400):
        m.submit(_frame(0.01 + i * 1e-3, "a", 0x271, data=DATA))
    states = set()
    while m.next_delivery(2.0) is not None:
        states.add(m.error_state("a"))
    # p_hit ~ 0.89 per attempt: +8 per error, -1 per success drives "a" passive, then off
    assert m.counters.bus_off >= 1
    assert "passive" in states or m.error_state("a") == "passive"
    assert m.rec["rx"] > 0


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match="bit rates"):
        BusMedium(0)
    with pytest.raises(ValueError, match="random generator"):
        BusMedium(RATE, bit_error_rate=1e-4)
    with pytest.raises(ValueError, match="bit error rate"):
        BusMedium(RATE, bit_error_rate=1.5, rng=np.random.default_rng(0))


def test_memory_stays_bounded_under_overload() -> None:
    """150 % offered load for 20 s of bus time: the queue stops at its bound, frames beyond
    it are dropped and counted, the load windows are handed out and forgotten."""
    m = BusMedium(RATE, max_queue=64)
    period = 111 * T_BIT / 1.5  # one sender offering 1.5x what the bus carries
    t, n, delivered = 0.0, 0, 0
    for chunk in range(200):
        end = (chunk + 1) * 0.1
        while t < end:
            m.submit(_frame(t, "a", 0x271, data=DATA), quiet=True)
            t = (n := n + 1) * period
        while m.next_delivery(end) is not None:
            delivered += 1
        assert m.queued() <= 64
        assert len(m.drain_windows()) == 1
    assert m.counters.queue_drops > 0.3 * n
    assert m.quiet_frames == m.counters.frames > 0 and delivered == 0
    assert len(m._info) == 1 and len(m.quiet_latency.bins) < 200


def test_error_time_follows_the_phases_of_an_fd_frame() -> None:
    m = BusMedium(RATE, 2_000_000)
    # 29 nominal bits = 17 arbitration + 12 tail; 129 data-phase bits (0x555, 12 x 0x55, BRS)
    arb, fast = 17, 129
    assert m._error_time(10, arb, fast) == pytest.approx(10 / RATE)
    assert m._error_time(17 + 40, arb, fast) == pytest.approx(17 / RATE + 40 / 2e6)
    assert m._error_time(17 + 129 + 2, arb, fast) == pytest.approx(19 / RATE + 129 / 2e6)


def test_bus_off_silences_the_sender_for_its_recovery_time() -> None:
    """With (almost) every transmission hit, TEC climbs by 8 per attempt through error passive
    (then 8 bits of suspend before each retry) to bus-off, after which the sender is silent
    for 128 x 11 bit times and comes back error active."""
    m = BusMedium(RATE, bit_error_rate=0.5, rng=np.random.default_rng(0))
    m.submit(_frame(0.0, "a", 0x271, data=DATA))
    passive_seen = False
    t = 0.0
    while m.counters.bus_off == 0 and t < 1.0:
        t += 50 * T_BIT
        assert m.next_delivery(t) is None  # p_hit = 1 - 2^-108: nothing gets through
        passive_seen |= m.error_state("a") == "passive"
    assert passive_seen and m.counters.bus_off == 1
    assert m.counters.error_frames == 32  # 32 x 8 = 256
    assert m.tec["a"] == 0 and m.error_state("a") == "active"
    off_end = m._idle_at
    assert m._blocked["a"] == pytest.approx(off_end + 128 * 11 * T_BIT)
    # silent until then: the next attempt starts at the recovery time
    before = m.counters.error_frames
    m.next_delivery(m._blocked["a"] - T_BIT)
    assert m.counters.error_frames == before
    m.next_delivery(m._blocked["a"] + T_BIT)
    assert m.counters.error_frames == before + 1


def test_latency_histogram_quantiles_to_one_bit() -> None:
    from hilbench.network.latency import LatencyHistogram

    h = LatencyHistogram(T_BIT, cap=1000)
    values = [k * T_BIT + 0.5 * T_BIT for k in range(1, 101)]  # 1.5 .. 100.5 bit times
    for v in values:
        h.add(v)
    assert h.count == 100 and h.max_s == pytest.approx(values[-1])
    # rank floor(q (n - 1)), reported as its bin's upper edge: within one bit above the value
    for q in (0.0, 0.5, 0.99):
        want = sorted(values)[int(q * 99)]
        got = h.quantile(q)
        assert got is not None and want <= got <= want + T_BIT
    assert h.quantile(1.0) == pytest.approx(values[-1])
    h.add(5000 * T_BIT)  # beyond the cap: coarse bins of 64 bits, still bounded
    assert len(h.bins) == 101
    assert LatencyHistogram(T_BIT).quantile(0.5) is None


def _state(m: BusMedium) -> tuple[object, ...]:
    c = m.counters
    return (
        m.now,
        m.quiet_frames,
        dict(m.quiet_latency.bins),
        m.quiet_latency.max_s,
        (c.frames, c.arbitration_waits, c.queue_drops, c.error_frames, c.bus_off, c.busy_s),
        dict(m.tec),
        dict(m.rec),
        m.drain_windows(),
    )


@pytest.mark.parametrize("seed", range(6))
def test_a_quiet_template_is_the_same_as_its_copies(seed: int) -> None:
    """submit_quiet(template, t) (the periodic restbus: one template per message) leaves the
    medium exactly as submit(copy at t, quiet=True) does, deliveries of loud frames between
    them included: random senders, identifiers, shared senders, bit errors, full queues."""
    rng = np.random.default_rng(seed)
    templates = [
        _frame(0.0, f"s{rng.integers(4)}", int(rng.integers(0x100, 0x110)), data=bytes(int(n)))
        for n in rng.integers(0, 9, size=12)
    ]
    loud = [_frame(0.0, "bench", 0x0A0 + i, data=DATA) for i in range(3)]
    ber = float(rng.choice([0.0, 1e-4, 2e-3]))
    pair = [
        BusMedium(RATE, bit_error_rate=ber, rng=np.random.default_rng(seed), max_queue=8)
        for _ in range(2)
    ]
    got: list[list[tuple[int, float, float, int]]] = [[], []]
    t = 0.0
    for step in range(400):
        t_end = (step + 1) * 1e-3
        offers = sorted(rng.uniform(t, t_end, size=int(rng.integers(0, 12))))  # up to 2x the bus
        which = rng.integers(len(templates), size=len(offers))
        for j, m in enumerate(pair):
            for at, w in zip(offers, which, strict=True):
                tpl = templates[int(w)]
                if j == 0:
                    m.submit_quiet(tpl, float(at))
                else:
                    m.submit(
                        WireFrame(float(at), tpl.sender, tpl.arbitration_id, tpl.data),
                        quiet=True,
                    )
            if step % 7 == 0:
                f = loud[step % 3]
                m.submit(WireFrame(t, f.sender, f.arbitration_id, f.data))
            while (d := m.next_delivery(t_end)) is not None:
                got[j].append((d.frame.arbitration_id, d.t_start, d.t_delivered, d.attempts))
        t = t_end
    assert got[0] == got[1] and len(got[0]) > 30
    assert _state(pair[0]) == _state(pair[1])
    assert pair[0].quiet_frames > 500 and pair[0].counters.queue_drops > 0


def test_a_quiet_frame_with_a_histogram_of_its_own_is_not_background() -> None:
    """submit_quiet(template, t, hist): the bench's frames that nobody handles (VEH_*, GW_Diag,
    heartbeats) record their latency in their own histogram, exactly as the loud delivery
    would give it, and are not counted as restbus (quiet_frames)."""
    from hilbench.network.latency import LatencyHistogram

    loud, quiet = BusMedium(RATE), BusMedium(RATE)
    own = LatencyHistogram(T_BIT)
    bg = _frame(0.0, "rb", 0x100, data=DATA)
    mine = _frame(0.0, "sbw", 0x120, data=DATA)
    lat: list[float] = []
    for k in range(50):
        t = k * 1e-3
        for m in (loud, quiet):
            m.submit_quiet(bg, t)
        loud.submit(WireFrame(t, mine.sender, mine.arbitration_id, mine.data))
        quiet.submit_quiet(mine, t, own)
        lat += [d.latency_s for d in loud.deliveries_until(t + 1e-3)]
        assert quiet.deliveries_until(t + 1e-3) == []
    assert len(lat) == own.count == 50 and own.max_s == max(lat)
    assert quiet.quiet_frames == loud.quiet_frames == 50
    assert _state(loud)[4] == _state(quiet)[4]  # the same bus: frames, waits, busy time
