#!/usr/bin/env python3
"""Generate docs/scenario-reference.md from the scenario models (hilbench.scenario.reference).

.venv/bin/python scripts/gen_scenario_reference.py            # (re)write the file
.venv/bin/python scripts/gen_scenario_reference.py --check    # exit 1 if out of date
.venv/bin/python scripts/gen_scenario_reference.py --out -    # print to stdout
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from hilbench.scenario.reference import REFERENCE_DOC, render_scenario_reference  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="exit 1 if the file is out of date")
    parser.add_argument("--out", default=str(REFERENCE_DOC), help="output file, or - for stdout")
    args = parser.parse_args(argv)
    text = render_scenario_reference()
    out = Path(args.out)
    if args.check:
        current = out.read_text(encoding="utf-8") if out.is_file() else None
        if current != text:
            print(
                f"{out} is out of date: run python scripts/gen_scenario_reference.py",
                file=sys.stderr,
            )
            return 1
        print(f"{out} is up to date")
        return 0
    if args.out == "-":
        sys.stdout.write(text)
        return 0
    out.write_text(text, encoding="utf-8", newline="\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
