"""Controller step-time benchmark: MPC and UM-AMPC on recorded closed-loop inputs.

What is timed is exactly ``PredictiveController.step`` (delay estimate, horizon, model update,
prediction, constraint rows, QP update and solve; DAQP by default, ``--solver osqp`` for
OSQP).  Method (docs/benchmarks.md):

1. For each (scenario, controller, Np) one closed-loop run records the sequence of
   (state, feedback) the controller is fed, with the QP iteration count of every solve.
2. The recorded sequence is replayed ``--reps`` times through a fresh controller built from
   the same scenario; every replay reproduces the recorded commands (checked), so the timed
   work is the closed loop's own.  Percentiles are per replay; the table shows their medians.
3. Each configuration runs in a fresh spawned process (``--no-isolate`` to run in-process), so
   its peak RSS (``resource.getrusage``) is that of one VCU process running that controller.

Usage::

    .venv/bin/python scripts/bench_controllers.py --json bench.json
    .venv/bin/python scripts/bench_controllers.py --np 30 --controllers um-ampc --profile
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import multiprocessing as mp
import os
import platform
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks import ROOT
from benchmarks.profile import format_profile, profile_breakdown
from benchmarks.replay import (
    CONTROLLER_KINDS,
    DEFAULT_NP,
    REPLAY_TOL_RAD,
    SCENARIOS,
    SOLVERS,
    TARGETS_MS,
    load_config,
    nc_for,
    overrides_for,
    pct,
    peak_rss_mb,
    record,
    replay,
    summarise,
    with_solver,
)
from hilbench import kernels
from hilbench.control import predictive as predictive_module

# ------------------------------------------------------------------------------- one row


@dataclass(frozen=True)
class BenchConfig:
    """One row of the benchmark table."""

    scenario: str
    controller: str
    np: int
    reps: int = 5
    delay_peak_ts: float | None = 3.0
    steps: int | None = None
    profile: bool = False
    solver: str = "daqp"


def run_config(cfg: BenchConfig) -> dict[str, Any]:
    """Record, replay and summarise one configuration (also the spawned worker's entry)."""
    rss0 = peak_rss_mb()
    ov = overrides_for(cfg.controller, cfg.np, delay_peak_ts=cfg.delay_peak_ts)
    scn = load_config(SCENARIOS.get(cfg.scenario, Path(cfg.scenario)), ov, steps=cfg.steps)
    scn = with_solver(scn, cfg.solver)  # the loop is recorded and replayed with this solver
    load0 = os.getloadavg()[0]
    rec = record(scn)
    tm = replay(scn, rec, cfg.reps)
    wall, cpu, qp_cpu = summarise(tm.wall), summarise(tm.cpu), summarise(tm.qp_cpu)
    # the step against its own QP solve, step by step on the same replays (CPU time)
    ratio = float(
        np.median(
            [np.median(c) / max(np.median(q), 1) for c, q in zip(tm.cpu, tm.qp_cpu, strict=True)]
        )
    )
    target = TARGETS_MS.get((cfg.controller, cfg.np))

    def verdict(p99: float) -> str:
        return "-" if target is None else ("PASS" if p99 < target else "FAIL")

    row: dict[str, Any] = {
        "scenario": cfg.scenario,
        "controller": cfg.controller,
        "solver": cfg.solver,
        "np": cfg.np,
        "nc": int(np.max(rec.ncs)) if rec.ncs else nc_for(cfg.np),
        "np_seen": sorted(set(rec.nps)),
        "steps": len(rec.inputs),
        "reps": cfg.reps,
        "delay_bound_max": int(np.max(rec.bounds)) if rec.bounds else 0,
        **wall,
        "cpu": cpu,
        "qp_cpu": qp_cpu,
        "step_over_qp_p50": ratio,
        "cpu_p99_over_p50": cpu["p99_ms"] / cpu["p50_ms"] if cpu["p50_ms"] else math.nan,
        "kernels": kernels.kind(),
        "iter_p50": pct(rec.iterations, 50),
        "iter_p99": pct(rec.iterations, 99),
        "iter_max": int(np.max(rec.iterations)) if rec.iterations else 0,
        "qp_solves": len(rec.iterations),
        "failures": tm.failures,
        "relaxations": rec.relaxations,
        "replay_max_diff_rad": tm.replay_max_diff_rad,
        "rss_start_mb": rss0,
        "peak_rss_mb": peak_rss_mb(),
        "loadavg_1min": [load0, os.getloadavg()[0]],
        "commands_rad": rec.deltas,
        "target_p99_ms": target,
        "verdict": verdict(wall["p99_ms"]),
        "verdict_cpu": verdict(cpu["p99_ms"]),
    }
    if cfg.profile:
        row["profile"] = profile_breakdown(scn, rec)
    return row


def run_all(configs: list[BenchConfig], *, isolate: bool) -> list[dict[str, Any]]:
    """Run the configurations one after the other (one fresh process each when ``isolate``)."""
    if not isolate:
        return [run_config(c) for c in configs]
    rows: list[dict[str, Any]] = []
    ctx = mp.get_context("spawn")
    for c in configs:
        with ProcessPoolExecutor(max_workers=1, mp_context=ctx) as pool:
            rows.append(pool.submit(run_config, c).result())
    return rows


# ------------------------------------------------------------------------------- output


def format_table(rows: list[dict[str, Any]]) -> str:
    """A plain fixed-width table (pastes into Markdown as a code block)."""
    head = (
        f"{'scenario':<17} {'ctrl':<7} {'Np':>2} {'Nc':>2} {'steps':>5} {'D':>1} "
        f"{'p50':>7} {'p99':>7} {'max':>7} {'cpu p50':>7} {'cpu p99':>7} "
        f"{'it p50':>6} {'it p99':>6} {'fail':>4} {'RSS MB':>6} {'qp p50':>6} "
        f"{'st/qp':>5} {'99/50':>5}  target p99: wall/cpu"
    )
    lines = [
        "ms per PredictiveController.step (medians over replays); D: max delay bound, "
        "periods; it: QP iterations (DAQP: active-set, OSQP: ADMM)",
        head,
        "-" * len(head),
    ]
    for r in rows:
        c = r["cpu"]
        tgt = "-"
        if r["target_p99_ms"] is not None:
            tgt = f"< {r['target_p99_ms']:g} ms {r['verdict']}/{r['verdict_cpu']}"
        lines.append(
            f"{r['scenario']:<17} {r['controller']:<7} {r['np']:>2} {r['nc']:>2} "
            f"{r['steps']:>5} {r['delay_bound_max']:>1} {r['p50_ms']:>7.3f} {r['p99_ms']:>7.3f} "
            f"{r['max_ms']:>7.2f} {c['p50_ms']:>7.3f} {c['p99_ms']:>7.3f} "
            f"{r['iter_p50']:>6.0f} {r['iter_p99']:>6.0f} {r['failures']:>4} "
            f"{r['peak_rss_mb']:>6.1f} {r['qp_cpu']['p50_ms']:>6.3f} "
            f"{r['step_over_qp_p50']:>5.2f} {r['cpu_p99_over_p50']:>5.2f}  {tgt}"
        )
    lines.append(
        "qp p50: CPU ms of the QP solve call alone; st/qp: step CPU p50 / QP CPU p50 "
        "(target <= 3); 99/50: step CPU p99 / p50 (target <= 2); kernels: "
        + ", ".join(sorted({str(r.get("kernels", "?")) for r in rows}))
    )
    return "\n".join(lines)


def check_commands(rows: list[dict[str, Any]], path: Path) -> str:
    """Max |command difference| per row against the rows of an earlier JSON file, rad."""
    old = {
        (r["scenario"], r["controller"], r["np"]): r.get("commands_rad")
        for r in json.loads(path.read_text(encoding="utf-8"))["rows"]
    }
    lines = [f"closed-loop commands against {path}:"]
    for r in rows:
        key = (r["scenario"], r["controller"], r["np"])
        ref = old.get(key)
        if ref is None or len(ref) != len(r["commands_rad"]):
            lines.append(f"  {key}: no comparable row")
            continue
        diff = float(np.max(np.abs(np.subtract(r["commands_rad"], ref)))) if ref else 0.0
        lines.append(f"  {key}: max |diff| {diff:.3g} rad")
    return "\n".join(lines)


def environment() -> dict[str, Any]:
    """Versions and machine facts stored with the JSON."""
    import osqp
    import scipy

    src = sorted(Path(predictive_module.__file__).parent.glob("*.py"))  # the imported code
    digest = hashlib.sha256(b"".join(f.read_bytes() for f in src)).hexdigest()[:12]
    try:
        head = subprocess.run(
            ["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            check=False,
        ).stdout.strip()
    except OSError:
        head = "?"
    return {
        "hilbench_control": str(Path(predictive_module.__file__).parent),
        "git_head": head,
        "hilbench_control_sha256": digest,
        "loadavg": list(os.getloadavg()),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "osqp": getattr(osqp, "__version__", "?"),
        "machine": platform.machine(),
        "cpus": mp.cpu_count(),
        "time": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    p.add_argument("--scenarios", nargs="+", default=list(SCENARIOS), help="names or paths")
    p.add_argument("--controllers", nargs="+", default=list(CONTROLLER_KINDS))
    p.add_argument("--np", nargs="+", type=int, default=list(DEFAULT_NP), dest="nps")
    p.add_argument("--reps", type=int, default=5, help="replays per configuration")
    p.add_argument("--steps", type=int, default=None, help="cap the run length (periods)")
    p.add_argument(
        "--delay-peak-ts", type=float, default=3.0, help="UM-AMPC rows: Gaussian delay peak, Ts"
    )
    p.add_argument("--no-isolate", action="store_true", help="run all rows in this process")
    p.add_argument(
        "--solver",
        choices=SOLVERS,
        default="daqp",
        help="QP solver of the recorded loop and its replays (controller.solver; default "
        "daqp, the bench's default)",
    )
    p.add_argument("--profile", action="store_true", help="add the time breakdown per row")
    p.add_argument("--cprofile", action="store_true", help="with --profile: print cProfile too")
    p.add_argument("--json", type=Path, default=None, help="write the rows to this file")
    p.add_argument(
        "--check-commands",
        type=Path,
        default=None,
        metavar="JSON",
        help="compare every row's closed-loop commands with those of an earlier --json file "
        "(a code change that must not change outputs)",
    )
    args = p.parse_args(argv)
    for c in args.controllers:
        if c not in CONTROLLER_KINDS:
            p.error(f"--controllers: expected one of {CONTROLLER_KINDS}, got {c!r}")
    if args.reps < 1:
        p.error("--reps must be >= 1")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    configs = [
        BenchConfig(
            scenario=s,
            controller=c,
            np=n,
            reps=args.reps,
            delay_peak_ts=args.delay_peak_ts,
            steps=args.steps,
            profile=args.profile,
            solver=args.solver,
        )
        for s in args.scenarios
        for c in args.controllers
        for n in args.nps
    ]
    t0 = time.perf_counter()
    rows = run_all(configs, isolate=not args.no_isolate)
    print(format_table(rows))
    for r in rows:
        if r["replay_max_diff_rad"] > REPLAY_TOL_RAD:
            print(
                f"WARNING: replay differs from the recording by {r['replay_max_diff_rad']:.3g} rad"
            )
    if args.profile:
        for r in rows:
            print()
            print(format_profile(r))
            if args.cprofile:
                print(r["profile"]["cprofile_top"])
    print(f"\n{len(rows)} configurations in {time.perf_counter() - t0:.0f} s")
    if args.check_commands is not None:
        print()
        print(check_commands(rows, args.check_commands))
    if args.json is not None:
        doc = {"environment": environment(), "rows": rows}
        args.json.write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
