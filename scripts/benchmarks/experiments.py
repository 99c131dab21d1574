"""Scaling benchmark of the experiment executors: runs per minute with 1 and 2 workers.

A fixed small matrix (MPC and UM-AMPC x Gaussian peak 3 Ts x N seeds) of the paper's run
(ISO 3888-2 centreline, 120 km/h, Ts 20 ms, the whole track) runs in-process (1 worker) and
on the local process pool with 2 workers; the script prints runs per minute of each and
their ratio (ideal: 2.0 on two idle cores). The pool is warmed up first (one short run per
worker: spawning and importing hilbench takes ~1-3 s per worker); its start-up time is
printed separately. Not a test: timing depends on the machine and its load.

    .venv/bin/python scripts/bench_experiments.py [--seeds 6] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from hilbench.experiments.executors import InProcessExecutor, LocalExecutor, run_tasks
from hilbench.experiments.matrix import CompareMatrix, expand_matrix
from hilbench.experiments.tasks import RunTask, run_sim_task

SCENARIO = """\
name: bench-experiments
seed: 1
speed_kmh: 120.0
ts_s: 0.02
track:
  kind: iso3888-centreline
controller:
  kind: mpc
delay:
  kind: gaussian
  peak_ts: 3
"""


def _tasks(path: Path, seeds: int) -> list[RunTask]:
    m = CompareMatrix.from_options(
        controllers="mpc,um-ampc", distributions="gaussian", peaks="3", seeds=seeds, base_seed=1
    )
    return [r.task for r in expand_matrix(m, path)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=6, help="seeds per controller (runs = 2 x seeds)")
    ap.add_argument("--json", type=Path, default=None, help="also write the numbers here")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.yaml"
        path.write_text(SCENARIO, encoding="utf-8")
        tasks = _tasks(path, args.seeds)
        warm = [RunTask(i, str(path), overrides=(("duration_s", 0.1),)) for i in range(2)]
        rates: dict[str, float] = {}
        for workers in (1, 2):
            ex = InProcessExecutor() if workers == 1 else LocalExecutor(workers)
            with ex:
                t0 = time.perf_counter()
                run_tasks(run_sim_task, warm, ex)
                start = time.perf_counter() - t0
                t0 = time.perf_counter()
                run_tasks(run_sim_task, tasks, ex)
                dt = time.perf_counter() - t0
            rates[str(workers)] = 60.0 * len(tasks) / dt
            rate = rates[str(workers)]
            print(
                f"{workers} worker(s): {len(tasks)} runs in {dt:.1f} s = {rate:.1f} runs/min "
                f"(start-up {start:.1f} s)"
            )
    ratio = rates["2"] / rates["1"]
    print(f"speed-up 2 workers / 1 worker: {ratio:.2f}x (ideal 2.0 on two idle cores)")
    if args.json is not None:
        args.json.write_text(json.dumps({"runs_per_min": rates, "ratio": ratio}, indent=2) + "\n")


if __name__ == "__main__":
    main()
