"""The SBW mailbox and its latch rule (the paper's Fig. 2)."""

from __future__ import annotations

import pytest

from hilbench.delay import Command, Latch, MailboxPolicy, SbwClock, SbwMailbox
from hilbench.errors import ConfigError, NodeError

TS = 0.02


def cmd(seq: int, sent: float) -> Command:
    return Command(seq=seq, value=0.001 * seq, sent_s=sent)


def run(
    frames: list[tuple[Command, float]],
    *,
    t_end: float,
    clock: SbwClock | None = None,
    policy: MailboxPolicy = "newest-arrival",
) -> tuple[list[Latch], SbwMailbox]:
    """Offer each frame just before the first cycle start that may take it, then latch."""
    clock = clock or SbwClock(TS)
    mb = SbwMailbox(policy)
    todo = sorted(frames, key=lambda f: f[0].seq)
    latches = []
    for s in clock.starts_in(0.0, t_end):
        for f in [f for f in todo if f[1] <= s + 1e-9]:
            mb.offer(*f)
            todo.remove(f)
        latches.append(mb.latch(s))
    return latches, mb


def applied(latches: list[Latch]) -> list[int | None]:
    return [None if la.applied is None else la.applied.seq for la in latches]


def fig2_frames() -> list[tuple[Command, float]]:
    """u(k-4) .. u(k+1) with k = 4, sent at j Ts; (command, arrival time)."""
    delays = {0: 0.004, 1: 0.045, 2: 0.035, 3: 0.030, 4: 0.014, 5: 0.0}
    return [(cmd(j, j * TS), j * TS + d) for j, d in delays.items()]


@pytest.mark.parametrize("policy", ["newest-arrival", "newest-seq"])
def test_fig2_example(policy: MailboxPolicy) -> None:
    latches, mb = run(fig2_frames(), t_end=0.11, policy=policy)
    assert [la.at_s for la in latches] == pytest.approx([0.0, 0.02, 0.04, 0.06, 0.08, 0.10])
    # u(k-4) (seq 0) occupies three SBW cycles: [0.02, 0.08)
    assert applied(latches) == [None, 0, 0, 0, 2, 5]
    assert [la.fresh for la in latches] == [False, True, False, False, True, True]
    # u(k-3), u(k-1), u(k) (seq 1, 3, 4) are never applied: overwritten in the mailbox
    assert [[c.seq for c in la.overwritten] for la in latches] == [[], [], [], [], [1], [3, 4]]
    assert latches[3].arrived_s == pytest.approx(0.004)  # held: the original arrival
    assert mb.applied_count == 3 and mb.overwritten_count == 3 and mb.pending == 0


def test_frames_may_be_offered_in_any_arrival_order() -> None:
    mb = SbwMailbox()
    for c, arrived in reversed(fig2_frames()):
        mb.offer(c, arrived)
    latches = [mb.latch(j * TS) for j in range(6)]
    assert applied(latches) == [None, 0, 0, 0, 2, 5]
    assert [c.seq for c in latches[5].overwritten] == [3, 4]


def test_zero_delay_each_command_applies_at_its_own_cycle_start() -> None:
    frames = [(cmd(j, j * TS), j * TS) for j in range(10)]
    latches, _ = run(frames, t_end=10 * TS)
    assert applied(latches) == list(range(10))
    assert all(la.fresh and not la.overwritten for la in latches)
    assert [la.at_s for la in latches] == [la.applied.sent_s for la in latches if la.applied]


def test_mid_cycle_arrival_waits_for_next_start() -> None:
    latches, _ = run([(cmd(0, 0.0), 0.0), (cmd(1, 0.02), 0.031)], t_end=0.07)
    assert applied(latches) == [0, 0, 1, 1]
    assert [la.fresh for la in latches] == [True, False, True, False]


def test_at_or_after_tolerance_of_one_nanosecond() -> None:
    mb = SbwMailbox()
    mb.offer(cmd(0, 0.0), 0.04 + 0.5e-9)
    mb.offer(cmd(1, 0.0), 0.04 + 2e-9)
    assert applied([mb.latch(0.04)]) == [0]
    assert applied([mb.latch(0.06)]) == [1]


def test_overtaking_newest_arrival_lets_the_stale_frame_win() -> None:
    # seq 1 (sent 0.00) arrives after seq 2 (sent 0.02): both in the cycle before 0.04
    frames = [(cmd(1, 0.0), 0.035), (cmd(2, 0.02), 0.025)]
    latches, _ = run(frames, t_end=0.05)
    assert applied(latches) == [None, None, 1]
    assert [c.seq for c in latches[2].overwritten] == [2]


def test_overtaking_newest_seq_keeps_the_newer_frame() -> None:
    frames = [(cmd(1, 0.0), 0.035), (cmd(2, 0.02), 0.025)]
    latches, _ = run(frames, t_end=0.05, policy="newest-seq")
    assert applied(latches) == [None, None, 2]
    assert [c.seq for c in latches[2].overwritten] == [1]


def test_overtaking_across_cycles() -> None:
    # seq 2 applied at 0.04; the stale seq 1 arrives at 0.045
    frames = [(cmd(2, 0.02), 0.025), (cmd(1, 0.0), 0.045)]
    arrival, _ = run(frames, t_end=0.07)
    assert applied(arrival) == [None, None, 2, 1]  # a single buffer: stale overwrites
    seq, mb = run(frames, t_end=0.07, policy="newest-seq")
    assert applied(seq) == [None, None, 2, 2]  # older seq never replaces the applied one
    assert not seq[3].fresh and [c.seq for c in seq[3].overwritten] == [1]
    assert seq[3].arrived_s == pytest.approx(0.025)
    assert mb.applied_count == 1 and mb.overwritten_count == 1


def test_same_arrival_time_ties_go_by_offer_order() -> None:
    mb = SbwMailbox()
    mb.offer(cmd(7, 0.0), 0.01)
    mb.offer(cmd(6, 0.0), 0.01)
    la = mb.latch(0.02)
    assert la.applied == cmd(6, 0.0) and la.overwritten == (cmd(7, 0.0),)


def test_phase_offset_shifts_every_latch() -> None:
    clock = SbwClock(TS, 0.005)
    frames = [(cmd(j, j * TS), j * TS) for j in range(5)]
    latches, _ = run(frames, t_end=0.1, clock=clock)
    assert [la.at_s for la in latches] == pytest.approx([0.005, 0.025, 0.045, 0.065, 0.085])
    assert applied(latches) == [0, 1, 2, 3, 4]
    # a frame sent at 0.02 with 6 ms delay misses 0.025 only if it arrives after it
    late, _ = run([(cmd(0, 0.02), 0.026)], t_end=0.05, clock=clock)
    assert applied(late) == [None, None, 0]


def test_misuse() -> None:
    with pytest.raises(ConfigError):
        SbwMailbox("oldest")  # type: ignore[arg-type]
    mb = SbwMailbox()
    mb.latch(0.04)
    with pytest.raises(NodeError):
        mb.latch(0.02)
    mb.offer(cmd(0, 0.0), 0.01)  # arrived before the previous latch: taken at the next one
    assert mb.late_count == 1
    assert mb.latch(0.06).applied == cmd(0, 0.0)
    with pytest.raises(NodeError):
        mb.offer(cmd(1, 0.0), float("nan"))
