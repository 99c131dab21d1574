"""The SBW cycle clock."""

from __future__ import annotations

import pytest

from hilbench.delay import TIME_TOL_S, SbwClock
from hilbench.errors import ConfigError


def test_starts_in_half_open_window() -> None:
    c = SbwClock(0.02)
    assert c.starts_in(0.0, 0.1) == [0.0, 0.02, 0.04, 0.06, 0.08]
    assert c.starts_in(0.02, 0.04) == [0.02]
    assert c.starts_in(0.021, 0.04) == []
    assert c.starts_in(0.05, 0.05) == []


def test_starts_are_phase_plus_integer_times_cycle() -> None:
    c = SbwClock(0.02, 0.005)
    assert c.starts_in(0.0, 0.05) == [0.005, 0.025, 0.045]
    j = 10**7
    assert c.starts_in(c.start(j) - 0.001, c.start(j) + 0.001) == [0.005 + j * 0.02]
    assert c.next_start(0.0) == 0.005
    assert c.next_start(0.006) == 0.025


def test_tolerance_of_at_or_after() -> None:
    c = SbwClock(0.02)
    assert TIME_TOL_S == 1e-9
    # within 1 ns of a start counts as at it, on both window ends
    assert c.next_start(0.04 + 0.5e-9) == 0.04
    assert c.next_start(0.04 + 2e-9) == pytest.approx(0.06)
    assert c.starts_in(0.04 + 0.5e-9, 0.06 - 0.5e-9) == [0.04]
    assert c.starts_in(0.02, 0.04 + 0.5e-9) == [0.02]


def test_accumulated_windows_see_every_start_exactly_once() -> None:
    c = SbwClock(0.02)
    t = 0.0
    seen: list[float] = []
    for _ in range(50_000):  # t drifts by ~1e-12 s after 1000 s of += 0.02
        seen += c.starts_in(t, t + 0.02)
        t += 0.02
    assert len(seen) == 50_000
    assert seen[-1] == 49_999 * 0.02


def test_sbw_cycle_twice_the_period() -> None:
    c = SbwClock(0.04, 0.0)
    counts = [len(c.starts_in(k * 0.02, (k + 1) * 0.02)) for k in range(10)]
    assert counts == [1, 0] * 5


def test_bad_clock() -> None:
    with pytest.raises(ConfigError, match="cycle_s"):
        SbwClock(0.0)
    with pytest.raises(ConfigError, match="phase_s"):
        SbwClock(0.02, -0.001)
