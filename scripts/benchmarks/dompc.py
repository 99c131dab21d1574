"""do-mpc (CasADi + IPOPT) as a reference for hilbench's linear MPC: same problem, same states.

The problem (both solvers, every step k, Np periods, Nc moves)::

    min  sum_{j=1}^{Np} q_yaw (psi(j) - psi_ref(j))^2 + q_y (Y(j) - Y_ref(j))^2
         + sum_{i<Nc} r_du du_i^2
    s.t. x(j+1) = Ad x(j) + Bd u(j) + cd,    u(j) = u(k-1) + sum_{l<=min(j,Nc-1)} du_l,
         |du_i| <= du_max,  |u(j)| <= u_max

with (Ad, Bd, cd) the exact ZOH of the model linearised at the measured state and u(k-1)
(``hilbench.control.model``) and references at the predicted longitudinal positions, exactly as
``PredictiveController`` builds them.  hilbench runs its MPC with the state constraints
switched off (``controller.constraints.enabled: false``) and the soft lateral-acceleration
limit set out of reach (1000 g), so its slack stays 0 and it solves this same QP.

do-mpc expresses it directly: a discrete model with state [x, u(k-1)] and input du, the model
matrices as parameters (``set_p_fun``), the references and a move mask m_j (1 for j < Nc, 0
after: u(j) = u(j-1) + m_j du_j) as time-varying parameters.  Moves after Nc cost r_du du^2 but
act on nothing, so they are 0 at the optimum.

Timing: both sides are timed for the same work, from the measured state to the command:
hilbench's ``PredictiveController.step`` (delay estimate, linearisation and ZOH, references,
QP build and solve) against do-mpc's whole step (the same linearisation and ZOH, the model
matrices and references written into do-mpc's parameter structures, ``make_step``).
``make_step`` alone is also reported (``mk`` columns), so the ratio without do-mpc's share of
the model update is there to read too.

Usage::

    .venv/bin/python scripts/bench_dompc.py --json dompc.json
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from benchmarks.controllers import environment
from benchmarks.dompc_reference import (
    DEFAULT_BLOCK,
    DEFAULT_TOL_RAD,
    METHODS,
    TARGET_RATIO,
    TIGHT_OSQP,
    matched_overrides,
)
from benchmarks.dompc_workers import (
    CompareConfig,
    Pass,
    RecordedInputs,
    WorkerPair,
    step_interleaved_pass,
)
from benchmarks.replay import (
    DEFAULT_NP,
    SCENARIOS,
    SOLVERS,
    Recording,
    fresh_controller,
    load_config,
    pct,
    record,
    summarise,
    with_solver,
)
from hilbench.scenario import Scenario


def summarise_passes(passes: list[Pass]) -> dict[str, Any]:
    """Percentiles of one method (medians over its passes) and the do-mpc / hilbench ratios."""
    hw, hc = summarise([p.hil_wall for p in passes]), summarise([p.hil_cpu for p in passes])
    dw, dc = summarise([p.dm_wall for p in passes]), summarise([p.dm_cpu for p in passes])
    mw = summarise([p.dm_mk_wall for p in passes])
    mc = summarise([p.dm_mk_cpu for p in passes])
    return {
        "passes": len(passes),
        "hilbench": {"wall": hw, "cpu": hc},
        "dompc": {"wall": dw, "cpu": dc},
        "dompc_make_step": {"wall": mw, "cpu": mc},
        "hilbench_p50_ms": hw["p50_ms"],
        "hilbench_cpu_p50_ms": hc["p50_ms"],
        "hilbench_p99_ms": hw["p99_ms"],
        "dompc_p50_ms": dw["p50_ms"],
        "dompc_cpu_p50_ms": dc["p50_ms"],
        "dompc_p99_ms": dw["p99_ms"],
        "dompc_make_step_cpu_p50_ms": mc["p50_ms"],
        "nlpsol_p50_ms": pct(np.concatenate([p.nlpsol_ms for p in passes]), 50),
        "ipopt_iter_p50": pct(np.concatenate([p.ipopt_iters for p in passes]), 50),
        "ratio_p50": dw["p50_ms"] / hw["p50_ms"],
        "ratio_p99": dw["p99_ms"] / hw["p99_ms"],
        "ratio_cpu_p50": dc["p50_ms"] / hc["p50_ms"],
        "ratio_make_step_cpu_p50": mc["p50_ms"] / hc["p50_ms"],
    }


def compare(cfg: CompareConfig, pair: WorkerPair | None = None) -> dict[str, Any]:
    """Record the matched MPC's closed loop, then replay it through hilbench and do-mpc.

    Methods (``cfg.methods``, the first is the headline of the row's top-level keys):

    * ``block``: two persistent worker processes (``WorkerPair``; ``pair`` if given, else
      two started for this call), blocks of ``cfg.block`` steps alternating between them;
    * ``step``: one process, every step hilbench's ``step`` then do-mpc's ``make_step``.

    Each method makes ``cfg.reps`` passes, each with a fresh controller and do-mpc problem;
    percentiles are medians over the passes.  The same-problem check uses every pass.
    """
    for m in cfg.methods:
        if m not in METHODS:
            raise ValueError(f"methods: expected some of {METHODS}, got {m!r}")
    path = SCENARIOS.get(cfg.scenario, Path(cfg.scenario))
    scn: Scenario = load_config(path, matched_overrides(cfg.np), steps=cfg.steps)
    scn = with_solver(scn, cfg.solver)
    full = record(scn)
    rec = RecordedInputs(inputs=full.inputs, last=full.last)
    n = len(rec.inputs)
    by_method: dict[str, list[Pass]] = {}
    for m in cfg.methods:
        if m == "step":
            by_method[m] = [step_interleaved_pass(scn, rec, cfg.solver) for _ in range(cfg.reps)]
            continue
        with contextlib.ExitStack() as stack:
            wp = pair if pair is not None else stack.enter_context(WorkerPair())
            run = wp.time_passes if m == "time" else wp.passes
            by_method[m] = run(scn, rec, cfg.solver, cfg.reps, cfg.block)
    passes = [p for m in cfg.methods for p in by_method[m]]
    recorded = np.asarray(full.deltas)
    u_dm = passes[0].dm_u
    max_diff = max((float(np.max(np.abs(p.dm_u - recorded))) for p in passes if n), default=0.0)
    dm_spread = max((float(np.max(np.abs(p.dm_u - u_dm))) for p in passes if n), default=0.0)
    replay_diff = max(
        (float(np.max(np.abs(p.hil_delta - recorded))) for p in passes if n), default=0.0
    )
    tight_diff = verify_tight(path, cfg, full, u_dm) if n else 0.0
    du_max = fresh_controller(scn).du_max
    methods = {m: summarise_passes(by_method[m]) for m in cfg.methods}
    head = methods[cfg.methods[0]]
    return {
        "scenario": cfg.scenario,
        "solver": cfg.solver,
        "np": scn.controller.np,
        "nc": scn.controller.nc,
        "steps": n,
        "reps": cfg.reps,
        "block": cfg.block,
        "headline": cfg.methods[0],
        **head,
        "methods": methods,
        "hilbench_iter_p50": pct(full.iterations, 50),
        "max_abs_u_rad": float(np.max(np.abs(recorded))) if n else 0.0,
        "max_u0_diff_rad": max_diff,
        "max_u0_diff_rel_du_max": max_diff / du_max,
        "max_u0_diff_tight_rad": tight_diff,
        "dompc_pass_spread_rad": dm_spread,
        "hilbench_failures": max(p.hil_failures for p in passes),
        "replay_max_diff_rad": replay_diff,
        "loadavg_1min": os.getloadavg()[0],
        "same_problem": "PASS" if tight_diff < cfg.tol_rad else "FAIL",
        "speed_verdict": "PASS" if head["ratio_p50"] >= TARGET_RATIO else "FAIL",
        "speed_verdict_cpu": "PASS" if head["ratio_cpu_p50"] >= TARGET_RATIO else "FAIL",
    }


def verify_tight(
    path: Path, cfg: CompareConfig, rec: Recording, u_dm: npt.NDArray[np.float64]
) -> float:
    """Max |u0 difference| between do-mpc and hilbench's QP solved to OSQP eps 1e-8, rad.

    The verification controller is given the recorded command history before every step, so
    that it linearises at the same u(k-1) as do-mpc did.
    """
    scn = load_config(path, {**matched_overrides(cfg.np), **TIGHT_OSQP}, steps=cfg.steps)
    ctrl = fresh_controller(scn)
    d = ctrl._past.size
    padded = np.concatenate([np.zeros(d), np.asarray(rec.deltas)])  # padded[d + m] = u(m)
    worst = 0.0
    for i, (state, fb) in enumerate(rec.inputs):
        ctrl._past[:] = padded[i : d + i][::-1]  # u(i-1), u(i-2), ..., u(i-d)
        out = ctrl.step(state, fb)
        worst = max(worst, abs(out.delta - float(u_dm[i])))
    return worst


def format_table(rows: list[dict[str, Any]]) -> str:
    """One line per (configuration, method); the headline method first."""
    head = (
        f"{'scenario':<17} {'Np':>2} {'Nc':>2} {'steps':>5} {'method':<6} {'hil p50':>7} "
        f"{'hil cpu':>7} {'hil p99':>7} {'dm p50':>7} {'dm cpu':>7} {'dm p99':>7} "
        f"{'mk cpu':>7} {'nlpsol':>7} {'it':>2} {'ratio':>5} {'cpu ratio':>9} {'mk ratio':>8} "
        f"{'|du0| shipped':>13} "
        f"{'|du0| tight':>11}  same / >=20x wall/cpu"
    )
    lines = [
        "ms per step (medians over passes); method: time = two worker processes, each "
        "do-mpc block followed by hilbench for the same wall time; block = the same "
        "workers, blocks of equal step counts; step = one process, every step hilbench "
        "then do-mpc; hil/dm p50, p99: "
        "wall clock, cpu: thread CPU p50; hil: PredictiveController.step, dm: do-mpc's "
        "whole step (the same work: linearise + ZOH at the measured state, references, "
        "solve), mk: its make_step alone (CPU p50); nlpsol: the CasADi/IPOPT call (wall); "
        "it: IPOPT iterations p50; ratio: dm p50 / hil p50 (wall, then CPU), mk ratio: mk "
        "cpu / hil cpu; |du0|: max first-input difference to do-mpc, rad, with hilbench's "
        f"shipped solver and with OSQP at eps 1e-8 (same: tight < {DEFAULT_TOL_RAD:g}); "
        "verdicts on the first method's wall and CPU ratios",
        head,
        "-" * len(head),
    ]
    for r in rows:
        for k, (name, m) in enumerate(r["methods"].items()):
            lead = f"{r['scenario']:<17} {r['np']:>2} {r['nc']:>2} {r['steps']:>5}"
            tail = (
                f"{r['max_u0_diff_rad']:>13.2e} {r['max_u0_diff_tight_rad']:>11.2e}  "
                f"{r['same_problem']} / {r['speed_verdict']}/{r['speed_verdict_cpu']}"
            )
            if k:
                lead, tail = " " * len(lead), ""
            lines.append(
                f"{lead} {name:<6} {m['hilbench_p50_ms']:>7.3f} {m['hilbench_cpu_p50_ms']:>7.3f} "
                f"{m['hilbench_p99_ms']:>7.3f} {m['dompc_p50_ms']:>7.2f} "
                f"{m['dompc_cpu_p50_ms']:>7.2f} {m['dompc_p99_ms']:>7.2f} "
                f"{m['dompc_make_step_cpu_p50_ms']:>7.2f} "
                f"{m['nlpsol_p50_ms']:>7.2f} {m['ipopt_iter_p50']:>2.0f} {m['ratio_p50']:>5.1f} "
                f"{m['ratio_cpu_p50']:>9.1f} {m['ratio_make_step_cpu_p50']:>8.1f} "
                f"{tail}".rstrip()
            )
    return "\n".join(lines)


def versions() -> dict[str, str]:
    import casadi
    import do_mpc

    return {
        "do_mpc": str(getattr(do_mpc, "__version__", "?")),
        "casadi": str(getattr(casadi, "__version__", "?")),
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    p.add_argument("--scenarios", nargs="+", default=list(SCENARIOS), help="names or paths")
    p.add_argument("--np", nargs="+", type=int, default=list(DEFAULT_NP), dest="nps")
    p.add_argument("--reps", type=int, default=1, help="passes per configuration and method")
    p.add_argument("--steps", type=int, default=None, help="cap the run length (periods)")
    p.add_argument("--tol", type=float, default=DEFAULT_TOL_RAD, help="max |u0| difference, rad")
    p.add_argument(
        "--solver",
        choices=SOLVERS,
        default="daqp",
        help="hilbench's QP backend in the recorded loop and the timed passes (the tight "
        "check is OSQP at eps 1e-8)",
    )
    p.add_argument(
        "--methods",
        nargs="+",
        choices=METHODS,
        default=list(METHODS),
        help="time: two worker processes, each do-mpc block followed by hilbench for as "
        "long (the headline); block: the same workers, blocks of equal step counts; step: "
        "one process, alternating every step; the first one given is the verdict's",
    )
    p.add_argument("--block", type=int, default=DEFAULT_BLOCK, help="steps per block")
    p.add_argument(
        "--no-pin",
        action="store_true",
        help="time/block methods: leave both workers free to share CPUs (and caches)",
    )
    p.add_argument("--json", type=Path, default=None)
    args = p.parse_args(argv)
    if args.reps < 1 or args.block < 1:
        p.error("--reps and --block must be >= 1")
    t0 = time.perf_counter()
    load0 = os.getloadavg()[0]
    configs = [
        CompareConfig(
            scenario=s,
            np=n,
            reps=args.reps,
            steps=args.steps,
            tol_rad=args.tol,
            solver=args.solver,
            methods=tuple(dict.fromkeys(args.methods)),
            block=args.block,
        )
        for s in args.scenarios
        for n in args.nps
    ]
    if "block" in args.methods or "time" in args.methods:
        with WorkerPair(pin=not args.no_pin) as pair:
            rows = [compare(c, pair) for c in configs]
            pinned = pair.cpus
    else:
        rows = [compare(c) for c in configs]
        pinned = {}
    ver = versions()
    print(
        f"do-mpc {ver['do_mpc']}, CasADi {ver['casadi']} (IPOPT, MUMPS); hilbench QP: "
        f"{args.solver}; block {args.block} steps, workers pinned to CPUs {pinned or 'no'}; "
        "times in ms per step"
    )
    print(format_table(rows))
    loads = [load0] + [r["loadavg_1min"] for r in rows]
    print(
        f"\n{len(rows)} configurations in {time.perf_counter() - t0:.0f} s, "
        f"1-minute load average {min(loads):.1f}-{max(loads):.1f}"
    )
    if args.json is not None:
        doc = {
            "environment": {**environment(), **ver},
            "block_cpus": pinned,
            "rows": rows,
        }
        args.json.write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
