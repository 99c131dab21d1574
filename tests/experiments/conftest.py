"""Fixtures: a short, fast variant of the paper's scenario (tests/helpers.py write_fast)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.helpers import write_fast


@pytest.fixture
def fast_scenario(tmp_path: Path) -> Path:
    return write_fast(tmp_path)


def strip_wall_clock(metrics: dict[str, object]) -> dict[str, object]:
    """The metrics without their wall-clock part (``solver_ms``)."""
    return {k: v for k, v in metrics.items() if k != "solver_ms"}
