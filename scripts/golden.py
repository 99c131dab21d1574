"""Golden outputs: every shipped scenario, in sim and on the lockstep bench, as digests.

The consolidation rule (same bytes out): a refactor must not change what a run writes.  This
script runs each shipped scenario (``scenarios/*.yaml``, not the sweeps) with ``hilbench sim
--reproducible`` and ``hilbench run -i virtual`` (lockstep, the scenarios' own clock), each in
a fresh process with ``HILBENCH_KERNELS`` set, and records per output file its SHA-256
(bus.log, trace.csv, vcu.csv without its solver-time columns, ...) and metrics.json without
its wall-clock fields.

    python scripts/golden.py --write            # record tests/golden/outputs-<kernels>.json
    python scripts/golden.py                    # compare, print what differs (exit 1)

``tests/test_same_bytes.py`` runs the comparison.  Regenerate only for a change that means to
change outputs, and say so in the commit.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "tests" / "golden"
SEED = 3
# Keys of metrics.json that hold wall-clock measurements (they differ run to run by design).
WALL_KEYS = frozenset({"solver_ms", "run_wall_s", "wall_s", "kernels"})
# Columns of vcu.csv that hold wall-clock measurements (solver time, lateness).
WALL_COLUMNS = frozenset({"solve_ms", "late"})
# Files of a run directory compared byte for byte (scenario.yaml holds the output path).
# rendezvous.json describes the handshake (absolute paths of this checkout), not the run
SKIP_FILES = frozenset({"metrics.json", "scenario.yaml", "rendezvous.json"})


def shipped() -> list[Path]:
    return sorted((ROOT / "scenarios").glob("*.yaml"))


def strip_wall(obj: Any) -> Any:
    """metrics.json without its wall-clock fields (any depth)."""
    if isinstance(obj, dict):
        return {k: strip_wall(v) for k, v in sorted(obj.items()) if k not in WALL_KEYS}
    if isinstance(obj, list):
        return [strip_wall(v) for v in obj]
    return obj


def _content(f: Path) -> bytes:
    """The file's bytes; for vcu.csv without its wall-clock columns."""
    data = f.read_bytes()
    if f.name != "vcu.csv":
        return data
    rows = [line.split(",") for line in data.decode().splitlines()]
    keep = [i for i, name in enumerate(rows[0]) if name not in WALL_COLUMNS] if rows else []
    return "\n".join(",".join(r[i] for i in keep) for r in rows).encode()


def digest_dir(run_dir: Path) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for f in sorted(run_dir.iterdir()):
        if f.is_file() and f.name not in SKIP_FILES:
            out[f.name] = hashlib.sha256(_content(f)).hexdigest()
    out["metrics"] = strip_wall(json.loads((run_dir / "metrics.json").read_text()))
    return out


def _hilbench(args: list[str], kernels: str) -> None:
    env = dict(os.environ, HILBENCH_KERNELS=kernels, PYTHONHASHSEED="0")
    cmd = [sys.executable, "-m", "hilbench", *args, "--quiet", "--force"]
    proc = subprocess.run(cmd, env=env, cwd=ROOT, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(args)} exited {proc.returncode}:\n{proc.stderr[-2000:]}")


def collect(
    kernels: str, work: Path, names: list[str] | None = None, jobs: int = 2
) -> dict[str, Any]:
    """Run every shipped scenario (or ``names``) in both modes and return their digests.
    ``jobs`` runs (fresh processes) at a time: each run is its own process and directory, so
    the order they run in cannot change what they write."""
    runs: list[tuple[list[str], Path]] = []
    for scn in shipped():
        if names and scn.stem not in names:
            continue
        rel = str(scn.relative_to(ROOT))
        sim_dir, run_dir = work / f"{scn.stem}-sim", work / f"{scn.stem}-run"
        seed = ["--seed", str(SEED)]
        runs.append((["sim", rel, "--reproducible", *seed, "--out", str(sim_dir)], sim_dir))
        runs.append((["run", rel, "-i", "virtual", *seed, "--out", str(run_dir)], run_dir))
    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        for fut in [pool.submit(_hilbench, args, kernels) for args, _ in runs]:
            fut.result()
    result: dict[str, Any] = {}
    for scn in shipped():
        if not names or scn.stem in names:
            sim_dir, run_dir = work / f"{scn.stem}-sim", work / f"{scn.stem}-run"
            result[scn.stem] = {"sim": digest_dir(sim_dir), "run": digest_dir(run_dir)}
    return result


def golden_path(kernels: str) -> Path:
    return GOLDEN / f"outputs-{kernels}.json"


def differences(want: dict[str, Any], got: dict[str, Any]) -> list[str]:
    """One line per scenario/mode/file that differs (files new since the golden run do not
    count: a new output is an addition, not a change)."""
    lines: list[str] = []
    for name in sorted(set(want) | set(got)):
        if name not in got or name not in want:
            lines.append(
                f"{name}: {'missing from this run' if name not in got else 'not in golden'}"
            )
            continue
        for mode in ("sim", "run"):
            w, g = want[name][mode], got[name][mode]
            for key in sorted(w):  # a file the golden run did not write is an addition
                if w.get(key) != g.get(key):
                    lines.append(f"{name} {mode}: {key} differs")
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--write", action="store_true", help="record the golden digests")
    ap.add_argument("--kernels", choices=("python", "numba"), action="append")
    ap.add_argument("--only", action="append", help="scenario stem (repeatable)")
    ap.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1), help="runs at a time")
    args = ap.parse_args(argv)
    status = 0
    for kernels in args.kernels or ["python", "numba"]:
        with tempfile.TemporaryDirectory(prefix="hilbench-golden-") as tmp:
            got = collect(kernels, Path(tmp), args.only, args.jobs)
        path = golden_path(kernels)
        if args.write:
            GOLDEN.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps(got, indent=1, sort_keys=True) + "\n")
            print(f"wrote {path.relative_to(ROOT)} ({len(got)} scenarios)")
            continue
        want = json.loads(path.read_text())
        if args.only:
            want = {k: v for k, v in want.items() if k in args.only}
        diff = differences(want, got)
        print(f"{kernels}: {'same bytes' if not diff else f'{len(diff)} differences'}")
        for line in diff:
            print("  " + line)
        status |= bool(diff)
    return status


if __name__ == "__main__":
    raise SystemExit(main())
