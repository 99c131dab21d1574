"""Fixtures shared by every test directory."""

from __future__ import annotations

import os
import resource
from collections.abc import Iterator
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


#: Address space an in-process hard-edge case may add to the test process (MiB): a refused
#: input costs a few MiB; a 2.35 GiB trace or a 4.3 GiB zip bomb cannot fit (MemoryError,
#: a failed test, not a swapping machine).
EDGE_HEADROOM_MB = 1024


def _address_space() -> int:
    """This process's current address-space size (bytes), from /proc/self/statm."""
    with open("/proc/self/statm", encoding="ascii") as fh:
        pages = int(fh.read().split()[0])
    return pages * os.sysconf("SC_PAGE_SIZE")


@pytest.fixture(autouse=True)
def _edge_memory_cap(request: pytest.FixtureRequest) -> Iterator[None]:
    """Every case of the hard-edge suites (tests/*/test_edges_*.py) that runs in this process
    gets ``RLIMIT_AS`` = what the process has mapped + :data:`EDGE_HEADROOM_MB` (the CLI
    cases run in a child with their own cap, tests/edges.py); restored after the case."""
    if not request.node.module.__name__.rsplit(".", 1)[-1].startswith("test_edges_"):
        yield
        return
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    cap = _address_space() + (EDGE_HEADROOM_MB << 20)
    if hard != resource.RLIM_INFINITY:
        cap = min(cap, hard)
    resource.setrlimit(resource.RLIMIT_AS, (cap, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))
