"""Attribution of realtime deadline misses, fed synthetic probe gaps and node overruns."""

from __future__ import annotations

import pytest

from hilbench.realtime.attribution import (
    OVERRUN_FRACTION,
    Gap,
    Miss,
    attribute,
    classify,
    run_starts,
    stalled_s,
)
from hilbench.realtime.dilation import LADDER, NODE_FACTOR, SAFETY, choose_dilation

T0 = 1000.0


def miss(
    *,
    late: float,
    work: float = 0.001,
    budget: float = 0.02,
    tol: float = 0.002,
    cpu: int | None = 0,
    node: str = "plant",
    at: float = 1.0,
) -> Miss:
    return Miss(
        node=node,
        t_s=at,
        deadline=T0 + at,
        seen=T0 + at + late,
        budget_s=budget,
        work_cpu_s=work,
        step="integrate + publish state",
        tol_s=tol,
        cpu=cpu,
    )


def test_stalled_time_merges_overlapping_gaps_and_clips_to_the_window() -> None:
    gaps = [Gap(0, 1.0, 1.5), Gap(0, 1.2, 2.0), Gap(1, 0.0, 10.0), Gap(0, 3.0, 3.1)]
    assert stalled_s(gaps, 1.1, 3.05, cpu=0) == pytest.approx(0.9 + 0.05)
    assert stalled_s(gaps, 0.0, 10.0, cpu=1) == pytest.approx(10.0)
    assert stalled_s(gaps, 5.0, 6.0, cpu=0) == 0.0
    assert stalled_s(gaps, 5.0, 6.0) == pytest.approx(1.0)  # any CPU


def test_a_stall_covering_the_lateness_is_the_hosts() -> None:
    m = miss(late=0.030)  # 30 ms late
    stall = [Gap(0, T0 + 1.0 - 0.005, T0 + 1.0 + 0.029)]  # 34 ms gap across the deadline
    assert classify(m, stall) == "host-stall"


def test_a_stall_of_any_cpu_counts_unless_asked_for_the_nodes_own() -> None:
    # the nodes are a pipeline: the plant's CPU stalling delays the VCU as well
    m = miss(late=0.030, cpu=0)
    stall = [Gap(1, T0 + 0.99, T0 + 1.04)]
    assert classify(m, stall) == "host-stall"
    assert classify(m, stall, own_cpu_only=True) == "other"
    assert classify(miss(late=0.030, cpu=1), stall, own_cpu_only=True) == "host-stall"


def test_catch_up_misses_after_one_long_stall_are_all_the_hosts() -> None:
    # a 100 ms stall: the node comes back and works off five periods at once
    stall = [Gap(0, T0 + 0.995, T0 + 1.095)]
    late = [miss(late=1.095 - (1.0 + 0.02 * i) + 0.0005, at=1.0 + 0.02 * i) for i in range(5)]
    assert [m.late_s > m.tol_s for m in late] == [True] * 5
    assert {classify(m, stall) for m in late} == {"host-stall"}


def test_a_partial_stall_leaves_the_rest_of_the_lateness_to_explain() -> None:
    m = miss(late=0.030, tol=0.002)
    short = [Gap(0, T0 + 1.0, T0 + 1.0 + 0.020)]  # 20 of 30 ms: 10 ms unexplained > tol
    assert classify(m, short) == "other"
    enough = [Gap(0, T0 + 1.0, T0 + 1.0 + 0.0285)]  # 1.5 ms left <= tol
    assert classify(m, enough) == "host-stall"


def test_a_stall_before_the_deadline_inside_the_budget_counts() -> None:
    # the step began budget_s before the deadline; a stall during the step delays it too
    m = miss(late=0.010, budget=0.02)
    assert classify(m, [Gap(0, T0 + 0.985, T0 + 0.997)]) == "host-stall"
    assert classify(m, [Gap(0, T0 + 0.90, T0 + 0.975)]) == "other"  # before the window


def test_own_work_beyond_the_budget_is_a_bench_overrun() -> None:
    over = miss(late=0.015, work=OVERRUN_FRACTION * 0.02 + 1e-4)
    assert classify(over, []) == "bench-overrun"
    assert classify(miss(late=0.015, work=0.5 * 0.02), []) == "other"
    # a host stall explaining the lateness wins over a heavy step
    assert classify(over, [Gap(0, T0 + 1.0, T0 + 1.016)]) == "host-stall"
    # a stall inside the step inflates its measured CPU time: what is left is its own work
    inflated = miss(late=0.015, work=0.019, tol=0.0)
    assert classify(inflated, [Gap(0, T0 + 0.985, T0 + 0.995)]) == "other"
    assert classify(inflated, [Gap(0, T0 + 0.985, T0 + 0.9855)]) == "bench-overrun"


def test_verdicts_and_counts() -> None:
    assert attribute([], []).verdict == "clean"
    stall = [Gap(0, T0 + 0.99, T0 + 1.05)]
    host = [miss(late=0.03), miss(late=0.02, node="vcu", tol=0.0)]
    a = attribute(host, stall)
    assert a.verdict == "host-limited (2 misses, all host stalls)"
    assert a.by_node["vcu"]["host-stall"] == 1 and a.host_stalls == 2
    mixed = [*host, miss(late=0.03, at=5.0)]
    assert attribute(mixed, stall).verdict == "host-limited (3 misses: 2 host stalls, 1 other)"
    heavy = [*host, miss(late=0.03, at=5.0, work=0.019, node="vcu")]
    b = attribute(heavy, stall)
    assert b.verdict == "bench overruns (1)"
    assert b.overrun_steps == {"vcu: integrate + publish state": 1}


def test_misses_counted_but_not_kept_are_reported_as_unrecorded() -> None:
    stall = [Gap(0, T0 + 0.99, T0 + 1.05)]
    a = attribute([miss(late=0.03)], stall, counted={"plant": 4, "vcu": 0})
    assert a.misses == 4 and a.unrecorded == 3 and a.by_node["plant"]["unrecorded"] == 3
    assert a.verdict == "host-limited (4 misses: 1 host stalls, 3 other)"


def test_without_a_probe_nothing_is_called_a_host_stall() -> None:
    stall = [Gap(0, T0 + 0.99, T0 + 1.05)]
    a = attribute([miss(late=0.03)], stall, probe_ok=False)
    assert a.host_stalls == 0 and a.other == 1
    assert a.verdict == "unattributed (1 misses, no stall probe)"


@pytest.mark.parametrize(
    ("step_ms", "ts_ms", "expected"),
    [(0.1, 20.0, 1.0), (6.0, 20.0, 1.0), (6.1, 20.0, 1.5), (12.0, 20.0, 2.0), (60.0, 20.0, 10.0)],
)
def test_auto_dilation_is_the_smallest_ladder_step_that_fits(
    step_ms: float, ts_ms: float, expected: float
) -> None:
    d = choose_dilation(step_ms * 1e-3, ts_ms * 1e-3)
    assert d == expected
    assert SAFETY * step_ms <= OVERRUN_FRACTION * ts_ms * d + 1e-9
    smaller = [x for x in LADDER if x < d]
    assert all(SAFETY * step_ms > OVERRUN_FRACTION * ts_ms * x for x in smaller)


def test_a_slow_catch_up_after_a_stall_shares_the_stalls_cause() -> None:
    # a 100 ms stall, then the node gains only 5 ms a period: misses for 20 periods, most of
    # them with no stall inside their own one-period window
    stall = [Gap(0, T0 + 0.9995, T0 + 1.0995)]
    late = [miss(late=0.1 - 0.005 * i, at=1.0 + 0.02 * i) for i in range(19)]
    alone = [classify(m, stall) for m in late]
    assert alone.count("other") > 10  # judged one by one, the tail looks unexplained
    starts = run_starts(late)
    assert starts == [late[0].deadline - late[0].budget_s] * len(late)
    assert attribute(late, stall).host_stalls == len(late)


def test_a_run_of_misses_breaks_where_an_event_was_on_time() -> None:
    a = miss(late=0.03, at=1.0)
    b = miss(late=0.03, at=1.04)  # the event at 1.02 was on time: a new run
    assert run_starts([b, a]) == [b.deadline - b.budget_s, a.deadline - a.budget_s]
    other_node = miss(late=0.03, at=1.02, node="vcu")
    assert run_starts([a, other_node])[1] == other_node.deadline - other_node.budget_s


def test_auto_dilation_also_fits_the_worst_period_warm_up_included() -> None:
    # p99 alone would give 1.5 (3 x 6.1 ms <= 0.9 x 20 ms x 1.5); a 40 ms first period needs
    # NODE_FACTOR x 40 ms <= 0.9 x 20 ms x d: d >= 4.44, so 5
    assert choose_dilation(6.1e-3, 20e-3) == 1.5
    d = choose_dilation(6.1e-3, 20e-3, worst_s=40e-3)
    assert d == 5.0
    assert OVERRUN_FRACTION * 20.0 * d >= NODE_FACTOR * 40.0
    assert choose_dilation(6.1e-3, 20e-3, worst_s=1e-3) == 1.5  # a cheap worst changes nothing


def test_auto_dilation_also_fits_the_timed_bus_relay() -> None:
    # a relay that needs 0.7 s of CPU a bench second (a heavy restbus on a slow host) may take
    # RELAY_SHARE of a CPU with its RELAY_FACTOR margin: 2 x 0.7 / 0.5 = 2.8, so 3
    from hilbench.realtime.dilation import RELAY_FACTOR, RELAY_SHARE

    assert choose_dilation(1e-3, 20e-3) == 1.0
    d = choose_dilation(1e-3, 20e-3, relay_s_per_s=0.7)
    assert d == 3.0
    assert RELAY_SHARE * d >= RELAY_FACTOR * 0.7
    assert choose_dilation(1e-3, 20e-3, relay_s_per_s=0.05) == 1.0


def test_calibration_measures_the_relay_only_on_a_timed_realtime_bus() -> None:
    from hilbench.realtime.dilation import calibrate
    from hilbench.scenario import load_scenario
    from tests.helpers import PAPER

    timed = {
        "clock": {"mode": "realtime"},
        "bus": {"timing": {}, "restbus": [{"kind": "load", "load": 0.5}]},
    }
    cal = calibrate(load_scenario(PAPER, overrides=timed), base_dir=PAPER.parent, seconds=0.5)
    assert cal.relay_s_per_s is not None and cal.relay_s_per_s > 0
    assert "timed-bus relay" in cal.describe(0.02)
    assert cal.as_dict()["relay_cpu_s_per_bench_s"] == cal.relay_s_per_s
    plain = load_scenario(PAPER, overrides={"clock": {"mode": "realtime"}})
    assert calibrate(plain, base_dir=PAPER.parent, seconds=0.5).relay_s_per_s is None
