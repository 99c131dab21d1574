#!/usr/bin/env python3
"""Write the fault table of docs/faults.md from the fault tests' results.

The fault tests record (fault, case, outcome) rows; run them with the table switched on:

    HILBENCH_WRITE_FAULT_TABLE=1 .venv/bin/pytest -q tests/faults   # writes both files

or regenerate the table from the committed results:

    .venv/bin/python scripts/gen_fault_table.py            # tests/faults/fault_results.json
    .venv/bin/python scripts/gen_fault_table.py --check    # exit 1 if docs/faults.md is stale

Only the part of docs/faults.md between the two ``fault-table`` markers is written.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import OrderedDict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "tests" / "faults" / "fault_results.json"
DOC = ROOT / "docs" / "faults.md"
BEGIN = "<!-- fault-table:begin (scripts/gen_fault_table.py; do not edit by hand) -->"
END = "<!-- fault-table:end -->"

#: Table order (and the faults a complete table must list): area, fault name.
ORDER: tuple[tuple[str, str], ...] = (
    ("gateway", "loss"),
    ("gateway", "gilbert_elliott"),
    ("gateway", "duplicate"),
    ("gateway", "reorder"),
    ("gateway", "corrupt"),
    ("gateway", "outages"),
    ("gateway", "all gateway faults"),
    ("SBW", "corrupt command"),
    ("SBW", "counter fault"),
    ("SBW", "timeout (hold)"),
    ("SBW", "timeout (ramp-to-zero)"),
    ("VCU", "stale/missing state"),
    ("VCU", "NaN / out-of-range command"),
    ("clock", "stray clock frames"),
    ("fuzz", "fuzz (lockstep)"),
    ("fuzz", "fuzz (realtime)"),
    ("process", "SIGKILL vcu"),
    ("process", "SIGKILL gateway"),
    ("process", "SIGKILL plant"),
    ("process", "SIGKILL recorder"),
    ("process", "SIGSTOP vcu"),
    ("process", "Ctrl-C (virtual)"),
    ("process", "Ctrl-C (udp-netns)"),
    ("input", "bad scenario"),
    ("input", "bad DBC"),
    ("input", "bad CLI argument"),
)
MAX_CASES_SHOWN = 4


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def render(rows: list[dict[str, str]]) -> str:
    """The markdown table (between the markers) of ``rows``."""
    by_fault: OrderedDict[str, list[dict[str, str]]] = OrderedDict()
    for r in rows:
        by_fault.setdefault(r["fault"], []).append(r)
    area = {name: a for a, name in ORDER}
    order = [name for _, name in ORDER if name in by_fault]
    order += sorted(name for name in by_fault if name not in area)
    out = [
        BEGIN,
        "",
        "| area | fault | cases tried | outcome |",
        "| --- | --- | --- | --- |",
    ]
    for name in order:
        got = by_fault[name]
        cases = [r["case"] for r in got]
        shown = "; ".join(cases[:MAX_CASES_SHOWN])
        if len(cases) > MAX_CASES_SHOWN:
            shown += f"; ... ({len(cases)} cases)"
        elif len(cases) > 1:
            shown += f" ({len(cases)} cases)"
        outcomes = list(OrderedDict.fromkeys(r["outcome"] for r in got))
        out.append(
            f"| {area.get(name, '-')} | {_cell(name)} | {_cell(shown)} | "
            f"{_cell('; '.join(outcomes))} |"
        )
    out += ["", END]
    return "\n".join(out)


def splice(doc: str, table: str) -> str:
    """``doc`` with the text between the markers replaced by ``table``."""
    if BEGIN not in doc or END not in doc:
        return doc.rstrip("\n") + "\n\n" + table + "\n"
    head, rest = doc.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    return head + table + tail


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", type=Path, default=RESULTS)
    ap.add_argument("--doc", type=Path, default=DOC)
    ap.add_argument("--check", action="store_true", help="exit 1 if the doc is out of date")
    args = ap.parse_args(argv)
    rows = json.loads(args.results.read_text(encoding="utf-8"))
    doc = args.doc.read_text(encoding="utf-8") if args.doc.exists() else "# Faults\n"
    new = splice(doc, render(rows))
    if args.check:
        if new != doc:
            sys.stderr.write(f"{args.doc} is out of date: run scripts/gen_fault_table.py\n")
            return 1
        return 0
    args.doc.write_text(new, encoding="utf-8")
    sys.stdout.write(f"wrote the fault table of {args.doc} ({len(rows)} cases)\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
