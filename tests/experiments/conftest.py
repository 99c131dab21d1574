"""Fixtures: a short, fast variant of the paper's scenario (the lead-in plus the first gates)."""

from __future__ import annotations

from pathlib import Path

import pytest

FAST_SCENARIO = """\
name: fast
seed: 3
speed_kmh: 120.0
ts_s: 0.04
duration_s: {duration}
track:
  kind: iso3888-centreline
controller:
  kind: mpc
delay:
  kind: gaussian
  peak_ts: 3
"""


def write_fast(tmp: Path, duration: float = 3.6) -> Path:
    """A 120 km/h ISO 3888-2 run of ``duration`` s at Ts 40 ms (90 periods: ~0.5 s a run)."""
    p = tmp / "fast.yaml"
    p.write_text(FAST_SCENARIO.format(duration=duration), encoding="utf-8")
    return p


@pytest.fixture
def fast_scenario(tmp_path: Path) -> Path:
    return write_fast(tmp_path)


def strip_wall_clock(metrics: dict[str, object]) -> dict[str, object]:
    """The metrics without their wall-clock part (``solver_ms``)."""
    return {k: v for k, v in metrics.items() if k != "solver_ms"}
