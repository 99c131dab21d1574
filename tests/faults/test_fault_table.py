"""The committed fault table (docs/faults.md) lists every fault, and matches its results."""

from __future__ import annotations

import json

from tests.helpers import ROOT, load_script

from .conftest import RESULTS_JSON

DOC = ROOT / "docs" / "faults.md"


def _table_rows() -> dict[str, str]:
    text = DOC.read_text(encoding="utf-8")
    gen = load_script("gen_fault_table")
    body = text.split(gen.BEGIN, 1)[1].split(gen.END, 1)[0]
    rows = {}
    for line in body.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split(" | ")]
        if len(cells) == 4 and cells[0] not in ("area", "---"):
            rows[cells[1]] = cells[2]
    return rows


def test_the_committed_table_lists_every_fault() -> None:
    gen = load_script("gen_fault_table")
    rows = _table_rows()
    missing = [name for _, name in gen.ORDER if name not in rows]
    assert not missing, f"docs/faults.md lacks {missing}: run HILBENCH_WRITE_FAULT_TABLE=1 pytest"
    results = json.loads(RESULTS_JSON.read_text(encoding="utf-8"))
    bad = [r for r in results if r["fault"] == "bad scenario"]
    assert len(bad) >= 30 and len({r["case"] for r in bad}) == len(bad)


def test_the_committed_table_is_generated_from_the_results() -> None:
    gen = load_script("gen_fault_table")
    assert gen.main(["--check"]) == 0
