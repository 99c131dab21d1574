"""Fault tests: the fault-table collector (the short scenarios and the nothing-lost check are
in tests/helpers.py).

Every fault test records ``(fault, case, outcome)`` through the ``fault_table`` fixture.  With
``HILBENCH_WRITE_FAULT_TABLE=1`` the session writes them to ``tests/faults/fault_results.json``
and regenerates the table in ``docs/faults.md`` (``scripts/gen_fault_table.py``).
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from tests.helpers import load_script

RESULTS_JSON = Path(__file__).with_name("fault_results.json")
WRITE_ENV = "HILBENCH_WRITE_FAULT_TABLE"


@dataclass
class FaultTable:
    """Collects (fault, case, outcome) rows for docs/faults.md."""

    rows: list[dict[str, str]] = field(default_factory=list)

    def record(self, fault: str, case: str, outcome: str) -> None:
        self.rows.append({"fault": fault, "case": case, "outcome": outcome})


_TABLE = FaultTable()


@pytest.fixture(scope="session")
def fault_table() -> Iterator[FaultTable]:
    yield _TABLE
    if os.environ.get(WRITE_ENV) == "1" and _TABLE.rows:
        RESULTS_JSON.write_text(
            json.dumps(sorted(_TABLE.rows, key=lambda r: (r["fault"], r["case"])), indent=1) + "\n",
            encoding="utf-8",
        )
        gen = load_script("gen_fault_table")
        gen.main(["--results", str(RESULTS_JSON)])
