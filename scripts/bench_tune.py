"""A/B CPU time of a whole small ``hilbench tune`` process, two trees side by side (prints its
figures; issue 29's first target).

    .venv/bin/python scripts/bench_tune.py --old /tmp/hilbench-56ab7cd --reps 3

Runs ``python -m hilbench tune scenarios/paper-dlc-120.yaml --controller um-ampc -p 10 -n 4
-j 1 -q`` (the paper's scenario, 10 particles x 4 iterations, one worker: 80 runs at tune's
default 2 seeds) in a fresh process per tree (``--old``: a ``git archive`` of the earlier
code; new: this checkout), each with ``PYTHONPATH`` at its tree and its own scenario file,
alternating old, new, old, new, ... so both see the same load.  Measured per process: user +
system CPU of the process and its children (``os.wait4``), and wall time.  One warm-up process
per tree first (numba compiles into each tree's own cache; not counted).  Prints the medians,
the ratio old / new of CPU (the issue asks >= 2.4), the best swarm fitness each reported (the
two trees must agree where their defaults agree), and the machine's load before and after.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]


def _cmd(tree: Path, out: Path, particles: int, iterations: int) -> list[str]:
    return [
        sys.executable,
        "-m",
        "hilbench",
        "tune",
        str(tree / "scenarios" / "paper-dlc-120.yaml"),
        "--controller",
        "um-ampc",
        "-p",
        str(particles),
        "-n",
        str(iterations),
        "-j",
        "1",
        "-q",
        "--no-svg",
        "--force",
        "--out",
        str(out),
    ]


def _one(tree: Path, particles: int, iterations: int) -> dict[str, Any]:
    with tempfile.TemporaryDirectory(prefix="bench-tune-") as tmp:
        out = Path(tmp) / "tune"
        env = dict(os.environ, PYTHONPATH=str(tree), PYTHONHASHSEED="0")
        t0 = time.perf_counter()
        proc = subprocess.Popen(
            _cmd(tree, out, particles, iterations),
            env=env,
            cwd=tree,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
        )
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t0
        err = proc.stderr.read().decode(errors="replace") if proc.stderr else ""
        if os.waitstatus_to_exitcode(status) != 0:
            raise SystemExit(f"tune in {tree} failed:\n{err[-2000:]}")
        best = None
        result = out / "tune.json"
        if result.exists():
            data = json.loads(result.read_text(encoding="utf-8"))
            best = data.get("fitness") if isinstance(data, dict) else None
    return {"cpu_s": usage.ru_utime + usage.ru_stime, "wall_s": wall, "best": best}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--old", type=Path, required=True, help="the earlier tree (git archive)")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--particles", type=int, default=10)
    ap.add_argument("--iterations", type=int, default=4)
    args = ap.parse_args()
    trees = {"old": args.old.resolve(), "new": ROOT}
    print(f"load before: {os.getloadavg()}")
    for name, tree in trees.items():  # warm-up: each tree's numba cache, imports
        w = _one(tree, 2, 1)
        print(f"warm-up {name}: cpu {w['cpu_s']:.2f} s")
    got: dict[str, list[dict[str, Any]]] = {"old": [], "new": []}
    for rep in range(args.reps):
        for name, tree in trees.items():
            r = _one(tree, args.particles, args.iterations)
            got[name].append(r)
            print(f"rep {rep + 1} {name}: cpu {r['cpu_s']:.2f} s, wall {r['wall_s']:.2f} s")
    med = {n: statistics.median(r["cpu_s"] for r in rs) for n, rs in got.items()}
    wall = {n: statistics.median(r["wall_s"] for r in rs) for n, rs in got.items()}
    print(
        f"tune {args.particles} x {args.iterations}, one worker, median of {args.reps}: "
        f"old cpu {med['old']:.2f} s (wall {wall['old']:.2f}), "
        f"new cpu {med['new']:.2f} s (wall {wall['new']:.2f}); "
        f"cpu old / new = {med['old'] / med['new']:.2f}"
    )
    print(f"best fitness: old {got['old'][0]['best']}, new {got['new'][0]['best']}")
    print(f"load after: {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
