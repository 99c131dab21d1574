"""Fixtures shared by every test directory."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

SHOTS_ENV = "HILBENCH_SHOTS"


@pytest.fixture
def shots(tmp_path: Path) -> Path:
    """Where a test writes the screenshots and figures it produces.

    ``HILBENCH_SHOTS=dir`` keeps them (in ``dir``, named by the test); otherwise they go to the
    test's ``tmp_path / "shots"``. The tests assert on the files either way."""
    keep = os.environ.get(SHOTS_ENV)
    d = Path(keep) if keep else tmp_path / "shots"
    d.mkdir(parents=True, exist_ok=True)
    return d
