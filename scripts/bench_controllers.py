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
import cProfile
import gc
import hashlib
import io
import json
import math
import multiprocessing as mp
import os
import platform
import pstats
import resource
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from hilbench import kernels
from hilbench.control import predictive as predictive_module
from hilbench.control import qp as qp_module
from hilbench.control import step_kernel
from hilbench.control.base import ControlOutput
from hilbench.control.model import continuous_jacobian, discretise
from hilbench.control.prediction import predict_stacked
from hilbench.control.predictive import PredictiveController
from hilbench.control.qp import DenseQp, QpResult
from hilbench.delay.types import DelayFeedback
from hilbench.scenario import Scenario, load_scenario
from hilbench.scenario.controller import adaptive_horizon
from hilbench.sim.runner import build_bench, max_steps
from hilbench.vehicle.state import VehicleState

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS: dict[str, Path] = {
    "paper-dlc-120": ROOT / "scenarios" / "paper-dlc-120.yaml",
    "followable-dlc-80": ROOT / "scenarios" / "followable-dlc-80.yaml",
}
CONTROLLER_KINDS = ("mpc", "um-ampc")
DEFAULT_NP = (20, 30, 50, 80)
#: p99 step-time targets in ms, by (controller, Np)
TARGETS_MS: dict[tuple[str, int], float] = {
    ("mpc", 30): 1.0,
    ("um-ampc", 30): 1.0,
    ("um-ampc", 80): 3.0,
}
#: a replayed command may differ from the recorded one by this much (rad); both runs are the
#: same arithmetic on the same inputs, so anything above rounding means the replay is not
#: the closed loop's work
REPLAY_TOL_RAD = 1e-9

FloatArray = npt.NDArray[np.float64]


def nc_for(np_: int, n: int = 4) -> int:
    """Nc = round(Np / n) >= 1 (the rule of ``adaptive_horizon``, used for MPC rows too)."""
    return max(1, min(np_, round(np_ / n)))


def overrides_for(controller: str, np_: int, *, delay_peak_ts: float | None) -> dict[str, object]:
    """Scenario overrides of one benchmark configuration.

    MPC: ``controller.np`` / ``nc``.  UM-AMPC: ``horizon.np_min = np_max = Np`` (Eq. 8 then
    always gives Np) and a Gaussian delay with peak ``delay_peak_ts`` Ts, so that the delay
    bound it estimates reaches that many periods.
    """
    ov: dict[str, object] = {"controller.kind": controller}
    if controller == "um-ampc":
        ov["controller.horizon.scaling"] = "paper"  # np_min / np_max pin Np in periods
        ov["controller.horizon.np_min"] = np_
        ov["controller.horizon.np_max"] = np_
        if delay_peak_ts is not None:
            ov["delay.kind"] = "gaussian"
            ov["delay.peak_ts"] = delay_peak_ts
            ov["delay.clip"] = "truncate"
    else:
        ov["controller.np"] = np_
        ov["controller.nc"] = nc_for(np_)
    return ov


def load_config(scenario: Path, overrides: dict[str, object], *, steps: int | None) -> Scenario:
    """Load the scenario with the overrides; ``steps`` caps the duration to that many periods."""
    scn = load_scenario(scenario, overrides=overrides)
    if steps is not None:
        scn = load_scenario(scenario, overrides={**overrides, "duration_s": steps * scn.ts_s})
    return scn


# ------------------------------------------------------------------------------- recording


@dataclass
class Recording:
    """What one closed-loop run fed its controller, and what the controller answered."""

    inputs: list[tuple[VehicleState, DelayFeedback]] = field(default_factory=list)
    deltas: list[float] = field(default_factory=list)
    last: list[float] = field(default_factory=list)  # u(k-1) before each step, rad
    nps: list[int] = field(default_factory=list)
    ncs: list[int] = field(default_factory=list)
    bounds: list[int] = field(default_factory=list)
    iterations: list[int] = field(default_factory=list)
    failed: list[bool] = field(default_factory=list)
    relaxations: int = 0


@contextmanager
def count_iterations(sink: list[int]) -> Iterator[None]:
    """Collect ``QpResult.iterations`` of every QP solve (either backend) inside the block."""
    originals = {cls: cls.solve for cls in (qp_module.DenseQp, qp_module.DaqpQp)}

    def counting(original: Callable[..., QpResult]) -> Callable[..., QpResult]:
        def solve(self: Any, *args: Any, **kwargs: Any) -> QpResult:
            res = original(self, *args, **kwargs)
            sink.append(res.iterations)
            return res

        return solve

    for cls, original in originals.items():
        cls.solve = counting(original)  # type: ignore[method-assign]
    try:
        yield
    finally:
        for cls, original in originals.items():
            cls.solve = original  # type: ignore[method-assign]


@contextmanager
def timed_qp(sink: list[int]) -> Iterator[None]:
    """Add the thread CPU time of every QP solve (both backends' ``solve``: DAQP's or OSQP's
    own call plus the few lines around it) to ``sink[0]``."""
    clock = time.thread_time_ns

    def timing(original: Callable[..., QpResult]) -> Callable[..., QpResult]:
        def solve(self: Any, *args: Any, **kwargs: Any) -> QpResult:
            t0 = clock()
            try:
                return original(self, *args, **kwargs)
            finally:
                sink[0] += clock() - t0

        return solve

    with (
        _patched(DenseQp, "solve", timing(DenseQp.solve)),
        _patched(qp_module.DaqpQp, "solve", timing(qp_module.DaqpQp.solve)),
    ):
        yield


def record(scn: Scenario) -> Recording:
    """Run the scenario's closed loop (the order of ``hilbench.sim.runner.simulate``)."""
    bench = build_bench(scn)
    track, vcu, gw, sbw = bench.track, bench.vcu, bench.gateway, bench.sbw
    ctrl = vcu.controller
    assert isinstance(ctrl, PredictiveController)
    rec = Recording()
    inner = ctrl.step

    def step(state: VehicleState, feedback: DelayFeedback) -> ControlOutput:
        rec.inputs.append((state, feedback))
        rec.last.append(float(ctrl._past[0]))
        out = inner(state, feedback)
        rec.deltas.append(out.delta)
        rec.nps.append(out.np)
        rec.ncs.append(out.nc)
        rec.bounds.append(out.delay_bound_steps)
        rec.failed.append(out.failed)
        return out

    ctrl.step = step  # type: ignore[method-assign]
    with count_iterations(rec.iterations):
        for k in range(max_steps(scn, track)):
            state = sbw.state
            if state.x >= track.x_end:
                break
            cmd, _ = vcu.step(state)
            release, _ = gw.on_command(cmd)
            sbw.receive(cmd, release)
            for ev in sbw.advance((k + 1) * scn.ts_s):
                for a in ev.arrivals:
                    vcu.on_arrival(a)
                vcu.on_latch(ev.report)
    rec.relaxations = ctrl.relaxations
    return rec


def fresh_controller(scn: Scenario) -> PredictiveController:
    """A controller built exactly as the bench builds it."""
    ctrl = build_bench(scn).vcu.controller
    assert isinstance(ctrl, PredictiveController)
    return ctrl


@dataclass
class Timings:
    """Step times of the replays, ns: wall clock and this thread's CPU time, one array each."""

    wall: list[npt.NDArray[np.int64]] = field(default_factory=list)
    cpu: list[npt.NDArray[np.int64]] = field(default_factory=list)
    qp_cpu: list[npt.NDArray[np.int64]] = field(default_factory=list)  # the QP solve's share
    replay_max_diff_rad: float = 0.0
    failures: int = 0  # fallback steps of the worst replay


def replay(scn: Scenario, rec: Recording, reps: int) -> Timings:
    """Time ``controller.step`` over the recording ``reps`` times (fresh controller each).

    Wall time is what a deadline sees; thread CPU time leaves out the time the thread was
    preempted, which on a shared machine is most of the tail.  Also returns the largest
    difference between a replayed and the recorded command (rad).
    """
    out = Timings()
    recorded = np.asarray(rec.deltas)
    n = len(rec.inputs)
    qp_ns = [0]  # thread CPU of the QP solves of the current step (the solver's own call)
    for _ in range(reps):
        ctrl = fresh_controller(scn)
        wall = np.empty(n, dtype=np.int64)
        cpu = np.empty(n, dtype=np.int64)
        qp = np.empty(n, dtype=np.int64)
        deltas = np.empty(n)
        failed = 0
        gc.collect()
        wclock, cclock = time.perf_counter_ns, time.thread_time_ns
        with timed_qp(qp_ns):
            for i, (state, fb) in enumerate(rec.inputs):
                qp_ns[0] = 0
                w0 = wclock()
                c0 = cclock()
                res = ctrl.step(state, fb)
                c1 = cclock()
                wall[i] = wclock() - w0
                cpu[i] = c1 - c0
                qp[i] = qp_ns[0]
                deltas[i] = res.delta
                failed += res.failed
        out.failures = max(out.failures, failed)
        out.wall.append(wall)
        out.cpu.append(cpu)
        out.qp_cpu.append(qp)
        if n:
            diff = float(np.max(np.abs(deltas - recorded)))
            out.replay_max_diff_rad = max(out.replay_max_diff_rad, diff)
    return out


def summarise(times: list[npt.NDArray[np.int64]]) -> dict[str, Any]:
    """Per-replay p50 / p99 / max / mean in ms, and their medians over the replays."""
    ms = [t / 1e6 for t in times]
    per_rep = {
        "p50": [_pct(t, 50) for t in ms],
        "p99": [_pct(t, 99) for t in ms],
        "max": [float(np.max(t)) if t.size else math.nan for t in ms],
        "mean": [float(np.mean(t)) if t.size else math.nan for t in ms],
    }
    return {
        **{f"{k}_ms": float(np.median(v)) for k, v in per_rep.items()},
        "per_rep_ms": per_rep,
    }


# ------------------------------------------------------------------------------- QP backend

SOLVERS = ("osqp", "daqp")


def with_solver(scn: Scenario, solver: str) -> Scenario:
    """``scn`` with ``controller.solver`` set to ``solver`` (hilbench's own backends)."""
    if solver not in SOLVERS:
        raise ValueError(f"solver: expected one of {SOLVERS}, got {solver!r}")
    ctl = scn.controller.model_copy(update={"solver": solver})
    return scn.model_copy(update={"controller": ctl})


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


def _pct(values: npt.ArrayLike, q: float) -> float:
    arr = np.asarray(values, dtype=np.float64)
    return float(np.percentile(arr, q)) if arr.size else math.nan


def peak_rss_mb() -> float:
    """This process's peak resident set size, MiB (Linux reports ru_maxrss in KiB)."""
    kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return kib / 1024.0 if sys.platform != "darwin" else kib / 2**20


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
        "iter_p50": _pct(rec.iterations, 50),
        "iter_p99": _pct(rec.iterations, 99),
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


# ------------------------------------------------------------------------------- profiling

#: profile buckets, in the order of a step
BUCKETS = (
    "delay estimator",
    "track lookups (curvature, references)",
    "horizon (Eq. 8)",
    "linearise + ZOH (Eq. 1-2; compiled: and the input models)",
    "input models (Gamma_i, Eq. 13-14)",
    "QP build, compiled (prediction, cost, rows, scaling)",
    "prediction (Eq. 10-12)",
    "constraint rows (Eq. 18)",
    "OSQP update (data + KKT refactorisation)",
    "OSQP solve (ADMM iterations)",
    "QP gather (dense -> CSC values)",
    "DAQP (bounds, data update, solve)",
    "cost, scaling, bookkeeping (rest)",
)


class _Timers:
    """Accumulated thread CPU time per bucket, s."""

    def __init__(self) -> None:
        self.total: dict[str, float] = dict.fromkeys(BUCKETS, 0.0)

    def wrap(self, bucket: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        clock = time.thread_time  # CPU time: preemption on a shared host is not the step's
        total = self.total

        def timed(*args: Any, **kwargs: Any) -> Any:
            t0 = clock()
            try:
                return fn(*args, **kwargs)
            finally:
                total[bucket] += clock() - t0

        return timed


class _TimedTrack:
    """Proxy of a track whose geometry lookups are timed."""

    def __init__(self, track: Any, timers: _Timers) -> None:
        self._track = track
        self._timers = timers

    def __getattr__(self, name: str) -> Any:
        attr = getattr(self._track, name)
        if name in ("y", "heading", "curvature", "reference"):
            return self._timers.wrap("track lookups (curvature, references)", attr)
        return attr


@contextmanager
def _patched(obj: Any, name: str, value: Any) -> Iterator[None]:
    old = getattr(obj, name)
    setattr(obj, name, value)
    try:
        yield
    finally:
        setattr(obj, name, old)


def profile_breakdown(scn: Scenario, rec: Recording) -> dict[str, Any]:
    """Where one replay's time goes, by bucket (wrapper timers), plus a cProfile top list.

    The timers (thread CPU time) wrap the functions ``PredictiveController.step`` calls (a few
    us of overhead per step); "rest" is the step's total minus the buckets.
    """
    import osqp

    timers = _Timers()
    ctrl = fresh_controller(scn)
    ctrl.track = _TimedTrack(ctrl.track, timers)
    est = ctrl.estimator
    for name in ("update", "bound_steps", "network_delay_bound_s"):
        setattr(est, name, timers.wrap("delay estimator", getattr(est, name)))
    ctrl._input_models = timers.wrap(  # type: ignore[method-assign]
        "input models (Gamma_i, Eq. 13-14)", ctrl._input_models
    )
    ctrl._constraints = timers.wrap(  # type: ignore[method-assign]
        "constraint rows (Eq. 18)", ctrl._constraints
    )
    pm = predictive_module
    sk = step_kernel
    lin = BUCKETS[3]
    osqp_update, osqp_solve = osqp.OSQP.update, osqp.OSQP.solve
    qp_solve = DenseQp.solve
    daqp_solve = qp_module.DaqpQp.solve
    total = 0.0
    with (
        _patched(pm, "adaptive_horizon", timers.wrap("horizon (Eq. 8)", adaptive_horizon)),
        _patched(pm, "continuous_jacobian", timers.wrap(lin, continuous_jacobian)),
        _patched(pm, "discretise", timers.wrap(lin, discretise)),
        _patched(sk, "prepare", timers.wrap(lin, sk.prepare)),
        _patched(sk, "build_qp", timers.wrap(BUCKETS[5], sk.build_qp)),
        _patched(pm, "predict_stacked", timers.wrap("prediction (Eq. 10-12)", predict_stacked)),
        _patched(osqp.OSQP, "update", timers.wrap(BUCKETS[8], osqp_update)),
        _patched(osqp.OSQP, "solve", timers.wrap(BUCKETS[9], osqp_solve)),
        _patched(DenseQp, "solve", timers.wrap(BUCKETS[10], qp_solve)),
        _patched(qp_module.DaqpQp, "solve", timers.wrap(BUCKETS[11], daqp_solve)),
    ):
        for state, fb in rec.inputs:
            t0 = time.thread_time()
            ctrl.step(state, fb)
            total += time.thread_time() - t0
    t = timers.total
    # DenseQp.solve contains the two OSQP calls; curvature lookups sit inside the horizon
    # bucket's caller (step), not inside adaptive_horizon, so no other nesting
    t[BUCKETS[10]] -= t[BUCKETS[8]] + t[BUCKETS[9]]
    t[BUCKETS[12]] = total - sum(v for k, v in t.items() if k != BUCKETS[12])
    n = max(1, len(rec.inputs))
    iters = max(1, sum(rec.iterations))
    prof = cProfile.Profile()
    ctrl2 = fresh_controller(scn)
    prof.enable()
    for state, fb in rec.inputs:
        ctrl2.step(state, fb)
    prof.disable()
    buf = io.StringIO()
    pstats.Stats(prof, stream=buf).sort_stats("tottime").print_stats(12)
    return {
        "steps": len(rec.inputs),
        "mean_step_ms": 1e3 * total / n,
        "buckets_ms_per_step": {k: 1e3 * v / n for k, v in t.items()},
        "share": {k: v / total if total > 0 else 0.0 for k, v in t.items()},
        "osqp_us_per_iteration": 1e6 * t[BUCKETS[9]] / iters,
        "cprofile_top": buf.getvalue(),
    }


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


def format_profile(row: dict[str, Any]) -> str:
    prof = row["profile"]
    per_it = prof["osqp_us_per_iteration"]
    osqp = f", OSQP {per_it:.1f} us/iteration" if per_it > 0 else ""
    lines = [
        f"profile {row['scenario']} {row['controller']} Np {row['np']} "
        f"({prof['steps']} steps, mean CPU {prof['mean_step_ms']:.3f} ms/step{osqp})"
    ]
    for k in BUCKETS:
        ms = prof["buckets_ms_per_step"][k]
        if ms == 0.0:
            continue  # the other solver's buckets
        lines.append(f"  {k:<42} {ms:>8.3f} ms {100 * prof['share'][k]:>6.1f} %")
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
