"""A/B throughput of two hilbench trees, side by side in one run (prints its figures).

    .venv/bin/python scripts/bench_ab.py --old /tmp/hilbench-e25c45f --reps 5

Each tree (``--old``: a checkout or ``git archive`` of the earlier code; new: this checkout)
runs in its own subprocess with ``PYTHONPATH`` pointing at it, on its own scenario files, and
the two alternate (old, new, old, new, ...) so both see the same load.  Measured per tree:

* ``sim``: simulated seconds per wall second of ``simulate`` (in-process, no bus; import and
  the first, warm-up run excluded) on the paper's scenario and the followable one;
* ``lockstep``: the same for a three-process lockstep bench (``run_bench``) on ``virtual`` and
  ``udp-netns``, the run phase (start to STOP, the plant's ``run_wall_s``) and the whole call.

Prints the medians over ``--reps`` rounds and the ratio new / old of each; the machine (CPU
model, load averages before and after) and the kernels each tree ran (``hilbench.kernels``;
the old tree predates them: pure Python).  ``--json FILE`` keeps everything.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]

WORKER = r"""
import json, sys, tempfile, time
from pathlib import Path
from hilbench.scenario import load_scenario
from hilbench.sim.runner import simulate
root, what, target, seed = Path(sys.argv[1]), sys.argv[2], sys.argv[3], int(sys.argv[4])
import hilbench
if (Path(hilbench.__file__).parent / "kernels.py").exists():  # not an editable install's
    from hilbench import kernels
    kind = kernels.kind()
else:
    kind = "python (predates hilbench.kernels)"
path = root / "scenarios" / target
out = {"kernels": kind}
if what == "sim":
    scn = load_scenario(path, overrides={"seed": seed})
    simulate(scn, base_dir=path.parent, include_timing=False)  # warm-up (and compile)
    t = time.perf_counter()
    r = simulate(scn, base_dir=path.parent, include_timing=False)
    wall = time.perf_counter() - t
    out.update(steps=r.steps, speed=r.steps * scn.ts_s / wall)
else:
    from hilbench.nodes import run_bench
    iface = what.split(":", 1)[1]
    scn = load_scenario(path, overrides={"seed": seed})
    with tempfile.TemporaryDirectory() as tmp:
        r = run_bench(scn, out_dir=Path(tmp), base_dir=path.parent, interface=iface)
    sim_s = int(r.metrics["samples"]) * scn.ts_s
    out.update(
        steps=int(r.metrics["samples"]),
        speed=sim_s / float(r.node_stats["plant"]["run_wall_s"]),
        speed_total=sim_s / r.wall_s,
    )
print(json.dumps(out))
"""

CASES = (
    ("sim", "paper-dlc-120.yaml"),
    ("sim", "followable-dlc-80.yaml"),
    ("lockstep:virtual", "paper-dlc-120.yaml"),
    ("lockstep:udp-netns", "paper-dlc-120.yaml"),
)


def run_one(tree: Path, what: str, scenario: str, seed: int) -> dict[str, Any]:
    env = dict(os.environ, PYTHONPATH=str(tree))
    proc = subprocess.run(
        [sys.executable, "-c", WORKER, str(tree), what, scenario, str(seed)],
        env=env,
        cwd=tree,
        capture_output=True,
        text=True,
        timeout=1800,
        check=False,
    )
    if proc.returncode != 0:
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-3:]
        raise SystemExit(f"{tree} {what} {scenario}: exit {proc.returncode}: {' | '.join(tail)}")
    result: dict[str, Any] = json.loads(proc.stdout.strip().splitlines()[-1])
    return result


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--old", type=Path, required=True, help="the earlier tree (its root)")
    p.add_argument("--reps", type=int, default=5)
    p.add_argument("--cases", nargs="*", default=None, help="e.g. sim lockstep:virtual")
    p.add_argument("--json", type=Path, default=None)
    args = p.parse_args(argv)
    trees = {"old": args.old.resolve(), "new": ROOT}
    cases = [c for c in CASES if args.cases is None or c[0] in args.cases]
    load0 = os.getloadavg()
    print(f"cpu: {cpu_model()}, {os.cpu_count()} CPUs; load before {load0}")
    results: dict[str, Any] = {}
    for what, scenario in cases:
        key = f"{what} {scenario}"
        got: dict[str, list[dict[str, Any]]] = {"old": [], "new": []}
        for rep in range(args.reps):
            for label in ("old", "new") if rep % 2 == 0 else ("new", "old"):
                got[label].append(run_one(trees[label], what, scenario, rep))
        row: dict[str, Any] = {"runs": got}
        for label in ("old", "new"):
            row[label] = statistics.median(r["speed"] for r in got[label])
            if "speed_total" in got[label][0]:
                row[f"{label}_total"] = statistics.median(r["speed_total"] for r in got[label])
        row["ratio"] = row["new"] / row["old"]
        results[key] = row
        total = ""
        if "old_total" in row:
            total = (
                f"; whole call {row['old_total']:.1f}x -> {row['new_total']:.1f}x "
                f"({row['new_total'] / row['old_total']:.2f}x)"
            )
        print(
            f"{key:<40} old {row['old']:6.1f}x  new {row['new']:6.1f}x real time  "
            f"new/old {row['ratio']:.2f}{total}  (steps {got['old'][0]['steps']}/"
            f"{got['new'][0]['steps']}; kernels old: {got['old'][0]['kernels']}, "
            f"new: {got['new'][0]['kernels']})",
            flush=True,
        )
    load1 = os.getloadavg()
    print(f"medians of {args.reps} rounds, old/new alternating; load after {load1}")
    if args.json:
        args.json.write_text(
            json.dumps({"cpu": cpu_model(), "load": [load0, load1], "results": results}, indent=1)
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
