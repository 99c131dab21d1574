"""The repository cites only what a user has: no file names or paths outside the checkout.

Earlier text cited two notes files and a shared folder that live beside the development
checkout but ship with neither the repository nor the wheel. Every fact a user needs is written
in docs/; this test keeps it that way.
"""

from __future__ import annotations

import re
from pathlib import Path

from tests.helpers import ROOT

# Built from pieces, so that this file does not contain the strings it looks for.
_DOT_MD = "." + "md"
_FORBIDDEN = (
    "REFER" + "ENCE" + _DOT_MD,
    "DES" + "IGN" + _DOT_MD,
    ".." + "/" + "shared",
    "/work" + "/" + "shared",
)
# Case-sensitive and not part of a longer name: docs/scenario-reference.md is ours.
PATTERN = re.compile(r"(?<![\w-])(?:" + "|".join(re.escape(s) for s in _FORBIDDEN) + ")")

SCANNED = ("hilbench", "scenarios", "docs", "tests", "scripts", "examples", "dbc", "README.md")
TEXT_SUFFIXES = {".py", ".md", ".yaml", ".yml", ".toml", ".txt", ".dbc", ".csv", ".sh", ".cfg"}


def _files() -> list[Path]:
    out: list[Path] = []
    for name in SCANNED:
        base = ROOT / name
        if base.is_file():
            out.append(base)
            continue
        for p in sorted(base.rglob("*")):
            if p.is_file() and p.suffix in TEXT_SUFFIXES and "__pycache__" not in p.parts:
                out.append(p)
    return out


def test_the_scan_sees_the_tree() -> None:
    files = _files()
    rel = {p.relative_to(ROOT).as_posix() for p in files}
    # the scan reaches every top-level place it is meant to (a wrong ROOT would find nothing)
    musts = ("README.md", "hilbench/vehicle/params.py", "docs/plant.md", "tests/test_citations.py")
    for must in musts:
        assert must in rel
    assert any(r.startswith("scenarios/") and r.endswith(".yaml") for r in rel)


def test_the_pattern_matches_what_it_must() -> None:
    for s in _FORBIDDEN:
        assert PATTERN.search(f"see {s} for details")
        assert PATTERN.search(f"({s})")
    assert not PATTERN.search("see docs/plant.md and docs/scenario-reference.md")


def test_no_file_cites_a_document_users_do_not_have() -> None:
    hits: list[str] = []
    for p in _files():
        text = p.read_text(encoding="utf-8", errors="replace")
        for n, line in enumerate(text.splitlines(), 1):
            if PATTERN.search(line):
                hits.append(f"{p.relative_to(ROOT)}:{n}: {line.strip()}")
    assert not hits, "cites a file users do not have (cite docs/ instead):\n" + "\n".join(hits)
