"""Wrap-around helpers for the 32-bit us stamps and 16-bit sequence numbers."""

from __future__ import annotations

import math
import random

import pytest

from hilbench.bus import (
    STAMP_PERIOD_S,
    s_to_wire_us,
    unwrap,
    unwrap_s,
    unwrap_seq,
    unwrap_us,
    wire_us_to_s,
    wrap_seq,
)
from hilbench.errors import BusError

W = 2**32


def test_unwrap_us_across_the_boundary() -> None:
    assert unwrap_us(5, W - 10) == W + 5  # stamp wrapped, reference not yet
    assert unwrap_us(W - 5, 3) == -5  # reference wrapped, stamp not yet
    assert unwrap_us(W - 5, 2 * W + 3) == 2 * W - 5
    assert unwrap_us(123, 123) == 123
    assert unwrap_us(0, W // 2) == 0  # exactly half a period: the earlier value


def test_unwrap_seq_across_the_boundary() -> None:
    assert unwrap_seq(2, 65534) == 65538
    assert unwrap_seq(65535, 1) == -1
    assert unwrap_seq(10, 3 * 65536 + 20) == 3 * 65536 + 10
    assert unwrap(3, 14, bits=4) == 19


def test_unwrap_recovers_any_value_within_half_a_period() -> None:
    rng = random.Random(7)
    for _ in range(2000):
        true = rng.randrange(-(10 * W), 10 * W)
        ref = true + rng.randrange(-(W // 2) + 1, W // 2)
        assert unwrap_us(true % W, ref) == true


def test_seconds_helpers() -> None:
    assert s_to_wire_us(1.0000004) == 1_000_000
    assert s_to_wire_us(STAMP_PERIOD_S + 2.5) == 2_500_000
    assert s_to_wire_us(-1e-6) == W - 1
    assert wire_us_to_s(2_500_000) == pytest.approx(2.5)
    assert unwrap_s(0.25, STAMP_PERIOD_S - 0.1) == pytest.approx(STAMP_PERIOD_S + 0.25, abs=1e-9)
    assert unwrap_s(STAMP_PERIOD_S - 0.25, 0.1) == pytest.approx(-0.25, abs=1e-9)


def test_wrap_seq() -> None:
    assert wrap_seq(65536 + 7) == 7
    with pytest.raises(BusError):
        wrap_seq(-1)


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_non_finite_stamps_raise(bad: float) -> None:
    with pytest.raises(BusError):
        s_to_wire_us(bad)
    with pytest.raises(BusError):
        unwrap_s(bad, 0.0)
