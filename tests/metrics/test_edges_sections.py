"""A sample near a section boundary lands in the same section in sim and on the bench
(issue 26): sections are assigned from x as the bus carries it (the DBC's 0.1 mm)."""

from __future__ import annotations

from typing import Any

import cantools
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hilbench.metrics.accumulator import SECTION_X_RESOLUTION_M, section_x
from tests.helpers import DBC

_DB: Any = cantools.database.load_file(str(DBC))
_POS: Any = _DB.get_message_by_name("VEH_Position")


def _bus_x(x: float) -> float:
    raw = _POS.encode({"X": x, "Y": 0.0, "AliveCounter": 0, "CRC": 0})
    return float(_POS.decode(raw)["X"])


def test_the_resolution_is_the_dbcs() -> None:
    assert _POS.get_signal_by_name("X").scale == SECTION_X_RESOLUTION_M


def test_the_reported_case() -> None:
    assert _bus_x(11.99999956) == 12.0 == section_x(11.99999956)
    assert not section_x(11.99999956) < 12.0  # in the next section, on both sides


@settings(max_examples=300, deadline=None)
@given(st.floats(-13000.0, 13000.0, allow_nan=False))
def test_section_x_is_what_the_bench_decodes(x: float) -> None:
    q = section_x(x)
    assert q == _bus_x(x)
    assert section_x(q) == q  # the bench's x (already quantised) stays as it is


@settings(max_examples=200, deadline=None)
@given(st.integers(-100000, 100000), st.floats(-0.49, 0.49))
def test_near_every_boundary_both_sides_agree(k: int, frac: float) -> None:
    boundary = k * SECTION_X_RESOLUTION_M
    x = boundary + frac * SECTION_X_RESOLUTION_M
    assert (section_x(x) < boundary) == (_bus_x(x) < boundary)


def test_in_process_edge_cases_run_under_a_memory_cap() -> None:
    import resource

    from tests.conftest import EDGE_HEADROOM_MB, _address_space

    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    assert soft != resource.RLIM_INFINITY
    assert soft <= _address_space() + (EDGE_HEADROOM_MB << 20)
    with pytest.raises(MemoryError):
        bytearray(2 * EDGE_HEADROOM_MB << 20)  # what a zip bomb or a huge trace would take
