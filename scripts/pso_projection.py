"""Project the paper's PSO budget from measured costs (prints its figures).

    .venv/bin/python scripts/pso_projection.py --runs 40 --workers 2

What ``hilbench tune`` runs per particle evaluation: the scenario (default the paper's, with
``controller.kind: um-ampc``) once per seed (``--seeds``, tune's default 2).  Measured here, on
the same tasks (``RunTask``, ``run_sim_task``, the tune worker's function):

1. the cost of one run in this process (thread CPU and wall, median over ``--runs`` runs, warm);
2. the same tasks on the local process pool (``--workers``), wall time: the pool's throughput;
3. the same tasks on a Dask ``LocalCluster`` (127.0.0.1, ``--workers`` processes of one thread,
   nothing leaves the machine): its throughput and, against the pool, the scheduling overhead
   per task.

The projection of the paper's budget (Table 3: 100 particles x 1000 iterations, each particle
``--seeds`` runs) treats every PSO iteration as a barrier (the swarm moves after all its
particles are scored, as tune does): an iteration on W workers costs ceil(P S / W) waves of
one run (the runs of an iteration are of similar length), plus the measured per-task
overhead.  Two machines: 16 cores (16 local workers), and a 4 x 16-core Dask cluster (64
workers), both assumed to run a run as fast as one core here (say so when quoting it).
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time
from pathlib import Path

from hilbench import kernels
from hilbench.experiments.executors import DaskExecutor, LocalExecutor, run_tasks
from hilbench.experiments.tasks import RunTask, run_sim_task

ROOT = Path(__file__).resolve().parents[1]


def tasks_for(scenario: Path, n: int) -> list[RunTask]:
    return [
        RunTask(
            index=i,
            scenario_path=str(scenario),
            overrides=(("controller.kind", "um-ampc"), ("seed", i)),
            include_timing=False,
            want_horizon=True,  # as tune's default f_time 'np' (the trace is read back)
        )
        for i in range(n)
    ]


def in_process(tasks: list[RunTask]) -> tuple[float, float]:
    run_sim_task(tasks[0])  # warm-up (imports, compiled kernels)
    cpu, wall = [], []
    for t in tasks:
        c0, w0 = time.thread_time(), time.perf_counter()
        run_sim_task(t)
        cpu.append(time.thread_time() - c0)
        wall.append(time.perf_counter() - w0)
    return statistics.median(cpu), statistics.median(wall)


def pooled(tasks: list[RunTask], workers: int) -> float:
    with LocalExecutor(workers) as ex:
        run_tasks(run_sim_task, tasks[:workers], ex)  # start and warm every worker
        t0 = time.perf_counter()
        run_tasks(run_sim_task, tasks, ex)
        return time.perf_counter() - t0


def dask_cluster(tasks: list[RunTask], workers: int) -> float:
    from distributed import Client, LocalCluster

    with (
        LocalCluster(  # type: ignore[no-untyped-call]
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
        ) as cluster,
        Client(cluster) as client,  # type: ignore[no-untyped-call]
    ):
        ex = DaskExecutor(client=client)
        run_tasks(run_sim_task, tasks[:workers], ex)  # warm every worker
        t0 = time.perf_counter()
        run_tasks(run_sim_task, tasks, ex)
        return time.perf_counter() - t0


def project(
    run_s: float, overhead_s: float, workers: int, particles: int, iters: int, seeds: int
) -> float:
    waves = math.ceil(particles * seeds / workers)
    per_task = run_s + overhead_s
    return iters * waves * per_task


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", type=Path, default=ROOT / "scenarios" / "paper-dlc-120.yaml")
    p.add_argument("--runs", type=int, default=40)
    p.add_argument("--workers", type=int, default=os.cpu_count() or 2)
    p.add_argument("--seeds", type=int, default=2)
    p.add_argument("--no-dask", action="store_true")
    args = p.parse_args(argv)
    tasks = tasks_for(args.scenario.resolve(), args.runs)
    print(f"kernels: {kernels.kind()}; load {os.getloadavg()}")
    cpu, wall = in_process(tasks)
    print(f"one run in-process: CPU {cpu:.3f} s, wall {wall:.3f} s (median of {args.runs})")
    w = args.workers
    t_pool = pooled(tasks, w)
    per_pool = t_pool * w / args.runs  # worker-seconds per run
    print(
        f"local pool, {w} workers: {args.runs} runs in {t_pool:.2f} s = "
        f"{per_pool:.3f} worker-s a run ({args.runs / t_pool:.1f} runs/s)"
    )
    overhead = max(0.0, per_pool - wall)
    if not args.no_dask:
        t_dask = dask_cluster(tasks, w)
        per_dask = t_dask * w / args.runs
        print(
            f"Dask LocalCluster, {w} workers: {args.runs} runs in {t_dask:.2f} s = "
            f"{per_dask:.3f} worker-s a run ({args.runs / t_dask:.1f} runs/s); "
            f"overhead vs the pool {1000 * (per_dask - per_pool):+.1f} ms a run"
        )
        overhead_dask = max(0.0, per_dask - wall)
    else:
        overhead_dask = overhead
    runs_total = 100 * 1000 * args.seeds
    print(
        f"paper budget: 100 particles x 1000 iterations x {args.seeds} seeds = "
        f"{runs_total} runs = {runs_total * cpu / 3600:.1f} CPU-hours at {cpu:.3f} s a run"
    )
    for label, workers, ov in (
        ("this machine (local pool)", w, overhead),
        ("16 cores (local pool)", 16, overhead),
        ("4 x 16 cores (Dask)", 64, overhead_dask),
    ):
        t = project(wall, ov, workers, 100, 1000, args.seeds)
        print(f"  {label:<28} {workers:>3} workers: {t / 3600:6.2f} h")
    print(f"load after {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
