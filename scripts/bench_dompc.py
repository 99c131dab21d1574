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
import gc
import json
import math
import multiprocessing as mp
import os
import sys
import time
import traceback
import warnings
from dataclasses import dataclass
from multiprocessing.connection import Connection
from multiprocessing.process import BaseProcess
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_controllers as bc

from hilbench.control.model import NX, continuous_jacobian, discretise
from hilbench.control.predictive import PredictiveController
from hilbench.delay.types import DelayFeedback
from hilbench.scenario import Scenario
from hilbench.vehicle.state import VehicleState

#: hilbench must be at least this many times faster (p50 step time ratio)
TARGET_RATIO = 20.0
#: timing methods: "time" (two worker processes, do-mpc blocks alternating with hilbench for
#: the same wall time; the headline), "block" (the same workers, blocks of equal step counts)
#: and "step" (one process, alternating every step)
METHODS = ("time", "block", "step")
#: steps per block of the block method (25 periods = 0.5 s of the 20 ms loop)
DEFAULT_BLOCK = 25
#: the first inputs of do-mpc and of hilbench's QP solved to a tight OSQP tolerance must agree
#: to this (rad); at the shipped tolerance (eps 1e-4 on the scaled QP) they differ by up to
#: ~1e-2 rad at Np 80, which is OSQP's accuracy, not a different problem (docs/benchmarks.md)
DEFAULT_TOL_RAD = 1e-4
#: OSQP settings of the verification solve (untimed)
TIGHT_OSQP: dict[str, object] = {
    "controller.solver": "osqp",
    "controller.osqp.eps_abs": 1e-8,
    "controller.osqp.eps_rel": 1e-8,
    "controller.osqp.max_iter": 200000,
}


def matched_overrides(np_: int) -> dict[str, object]:
    """hilbench's MPC reduced to the reference problem (no state limits, slack inactive)."""
    return {
        "controller.kind": "mpc",
        "controller.np": np_,
        "controller.nc": bc.nc_for(np_),
        "controller.constraints.enabled": False,
        "controller.constraints.lateral_accel_soft_g": 1000.0,
    }


def state_vector(s: VehicleState) -> npt.NDArray[np.float64]:
    """[vy, vx, psi, r, Y, X] (the model's state order)."""
    return np.array([s.vy, s.vx, s.psi, s.r, s.y, s.x])


def references(
    ctrl: PredictiveController, s: VehicleState, np_: int
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """(psi_ref, Y_ref) at j = 1..Np, as ``PredictiveController._solve`` computes them."""
    vg = s.vx * math.cos(s.psi) - s.vy * math.sin(s.psi)
    xs = np.asarray(s.x + vg * ctrl.ts * np.arange(1, np_ + 1), dtype=np.float64)
    return (
        np.asarray(ctrl.track.heading(xs), dtype=np.float64),
        np.asarray(ctrl.track.y(xs), dtype=np.float64),
    )


class DoMpcReference:
    """The reference problem in do-mpc, set up once; ``solve`` once per recorded step."""

    def __init__(self, ctrl: PredictiveController, np_: int, nc: int) -> None:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # optional do-mpc features not installed
                import do_mpc
        except ImportError as exc:  # pragma: no cover - depends on the environment
            raise SystemExit(
                "bench_dompc needs do-mpc and casadi: .venv/bin/pip install do-mpc casadi"
            ) from exc
        import casadi

        # casadi 3.8 warns that do-mpc calls numpy on casadi values; keep that legacy
        # behaviour (do-mpc is written for it) without the warning
        set_mode = getattr(casadi.GlobalOptions, "setNumpyMode", None)
        if set_mode is not None:
            set_mode(-1)
        self.ctrl, self.np, self.nc = ctrl, np_, nc
        cfg = ctrl.cfg
        model = do_mpc.model.Model("discrete", "SX")
        x = model.set_variable("_x", "x", shape=(NX, 1))
        u_prev = model.set_variable("_x", "u")
        du = model.set_variable("_u", "du")
        ad = model.set_variable("_p", "ad", shape=(NX, NX))
        bd = model.set_variable("_p", "bd", shape=(NX, 1))
        cd = model.set_variable("_p", "cd", shape=(NX, 1))
        mask = model.set_variable("_tvp", "m")
        psi_ref = model.set_variable("_tvp", "psi_ref")
        y_ref = model.set_variable("_tvp", "y_ref")
        u_now = u_prev + mask * du
        model.set_rhs("x", ad @ x + bd * u_now + cd)
        model.set_rhs("u", u_now)
        model.setup()
        mpc = do_mpc.controller.MPC(model)
        mpc.settings.n_horizon = np_
        mpc.settings.n_robust = 0
        mpc.settings.t_step = ctrl.ts
        mpc.settings.store_full_solution = False
        mpc.settings.supress_ipopt_output()
        track_cost = cfg.q_yaw * (x[2] - psi_ref) ** 2 + cfg.q_y * (x[4] - y_ref) ** 2
        mpc.set_objective(lterm=track_cost + cfg.r_du * du**2, mterm=track_cost)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            mpc.set_rterm(du=0.0)  # the increment cost is in lterm (du is the input)
        mpc.bounds["lower", "_u", "du"] = -ctrl.du_max
        mpc.bounds["upper", "_u", "du"] = ctrl.du_max
        mpc.bounds["lower", "_x", "u"] = -ctrl.u_max
        mpc.bounds["upper", "_x", "u"] = ctrl.u_max
        self._p = mpc.get_p_template(1)
        self._tvp = mpc.get_tvp_template()
        mpc.set_p_fun(lambda _t: self._p)
        mpc.set_tvp_fun(lambda _t: self._tvp)
        for k in range(np_ + 1):
            self._tvp["_tvp", k, "m"] = 1.0 if k < nc else 0.0
        # per-step writes go straight into the structures' flat storage (``master``) at
        # precomputed positions: ~0.1 ms per step, where writing entry by entry through the
        # struct indexing costs ~1.9 ms at Np 20 (do-mpc's own share must not be inflated)
        p_f, t_f = self._p.f, self._tvp.f
        self._p_idx = [*p_f["_p", 0, "ad"], *p_f["_p", 0, "bd"], *p_f["_p", 0, "cd"]]
        # stage k's cost is on x(k): k = 0 is a constant, k = Np is the terminal cost
        self._ref_j = [max(k, 1) - 1 for k in range(np_ + 1)]
        self._t_idx = [
            *(t_f["_tvp", k, "psi_ref"][0] for k in range(np_ + 1)),
            *(t_f["_tvp", k, "y_ref"][0] for k in range(np_ + 1)),
        ]
        mpc.setup()
        self.mpc = mpc
        self._started = False
        self.solver_s = 0.0  # wall time of the last nlpsol call (inside make_step)
        inner = mpc.solve

        def timed_solve() -> None:
            t0 = time.perf_counter()
            inner()
            self.solver_s = time.perf_counter() - t0

        mpc.solve = timed_solve  # make_step calls self.solve()

    def write(
        self,
        ad: npt.NDArray[np.float64],
        bd: npt.NDArray[np.float64],
        cd: npt.NDArray[np.float64],
        psi_ref: npt.NDArray[np.float64],
        y_ref: npt.NDArray[np.float64],
    ) -> None:
        """The step's model matrices and references into do-mpc's parameter structures."""
        self._p.master[self._p_idx] = np.concatenate([ad.ravel(order="F"), bd, cd])
        j = self._ref_j
        self._tvp.master[self._t_idx] = np.concatenate([psi_ref[j], y_ref[j]])

    def solve(self, state: VehicleState, last: float) -> DoMpcStep:
        """One step from the measured state to u(k), timed as a whole and in make_step."""
        fw0 = time.perf_counter_ns()
        fc0 = time.thread_time_ns()
        x = state_vector(state)
        a, b, c = continuous_jacobian(self.ctrl.params, x, last)
        model = discretise(a, b, c, self.ctrl.ts)
        self.write(model.ad, model.bd, model.cd, *references(self.ctrl, state, self.np))
        x0 = np.append(x, last).reshape(-1, 1)
        if not self._started:
            self.mpc.x0 = x0
            self.mpc.set_initial_guess()
            self._started = True
        w0 = time.perf_counter_ns()
        c0 = time.thread_time_ns()
        du0 = self.mpc.make_step(x0)
        c1 = time.thread_time_ns()
        w1 = time.perf_counter_ns()
        u = last + float(np.ravel(du0)[0])
        fc1 = time.thread_time_ns()
        fw1 = time.perf_counter_ns()
        stats = self.mpc.solver_stats
        if not stats.get("success", False):
            raise RuntimeError(f"IPOPT: {stats.get('return_status')}")
        return DoMpcStep(
            u=u,
            wall_ns=fw1 - fw0,
            cpu_ns=fc1 - fc0,
            make_step_wall_ns=w1 - w0,
            make_step_cpu_ns=c1 - c0,
            nlpsol_s=self.solver_s,
            iters=int(stats.get("iter_count", -1)),
        )


@dataclass(frozen=True)
class DoMpcStep:
    """One do-mpc step: u(k) rad; the whole step (model update, references, make_step) and
    make_step alone, wall and thread-CPU ns; nlpsol's wall time, s; IPOPT iterations."""

    u: float
    wall_ns: int
    cpu_ns: int
    make_step_wall_ns: int
    make_step_cpu_ns: int
    nlpsol_s: float
    iters: int


@dataclass(frozen=True)
class CompareConfig:
    scenario: str
    np: int
    reps: int = 1
    steps: int | None = None
    tol_rad: float = DEFAULT_TOL_RAD
    solver: str = "daqp"  # hilbench's QP backend (controller.solver) in the timed passes
    methods: tuple[str, ...] = METHODS  # the first one is the headline
    block: int = DEFAULT_BLOCK


@dataclass(frozen=True)
class RecordedInputs:
    """What both sides replay: the controller's (state, feedback) and u(k-1) of every step."""

    inputs: list[tuple[VehicleState, DelayFeedback]]
    last: list[float]


@dataclass
class Pass:
    """One timed pass over a recording: step times (ns) and answers of both sides."""

    hil_wall: npt.NDArray[np.int64]
    hil_cpu: npt.NDArray[np.int64]
    hil_delta: npt.NDArray[np.float64]
    hil_failures: int
    dm_wall: npt.NDArray[np.int64]
    dm_cpu: npt.NDArray[np.int64]
    dm_mk_wall: npt.NDArray[np.int64]
    dm_mk_cpu: npt.NDArray[np.int64]
    dm_u: npt.NDArray[np.float64]
    nlpsol_ms: npt.NDArray[np.float64]
    ipopt_iters: npt.NDArray[np.int64]


# ------------------------------------------------------------------- the two sides, by blocks


class _HilSide:
    """hilbench's controller over a slice of the recording (one side of a pass)."""

    def __init__(self, scn: Scenario, solver: str, rec: RecordedInputs) -> None:
        self.ctrl = bc.fresh_controller(bc.with_solver(scn, solver))
        n = len(rec.inputs)
        self.rec = rec
        self.wall, self.cpu = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)
        self.delta = np.zeros(n)
        self.failures = 0

    def run(self, a: int, b: int) -> None:
        """Steps a..b-1: ``PredictiveController.step``, wall and thread CPU time."""
        ctrl, inputs = self.ctrl, self.rec.inputs
        wclock, cclock = time.perf_counter_ns, time.thread_time_ns
        for i in range(a, b):
            state, fb = inputs[i]
            w0 = wclock()
            c0 = cclock()
            out = ctrl.step(state, fb)
            c1 = cclock()
            self.wall[i] = wclock() - w0
            self.cpu[i] = c1 - c0
            self.delta[i] = out.delta
            self.failures += out.failed

    def result(self) -> dict[str, Any]:
        return {
            "wall": self.wall,
            "cpu": self.cpu,
            "delta": self.delta,
            "failures": self.failures,
        }


class _DoMpcSide:
    """do-mpc's ``make_step`` over a slice of the recording (the other side of a pass)."""

    def __init__(self, scn: Scenario, rec: RecordedInputs) -> None:
        np_, nc = scn.controller.horizons(scn.ts_s)
        self.ref = DoMpcReference(bc.fresh_controller(scn), np_, nc)
        n = len(rec.inputs)
        self.rec = rec
        self.wall, self.cpu = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)
        self.mk_wall, self.mk_cpu = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)
        self.u, self.nlpsol_ms = np.zeros(n), np.zeros(n)
        self.iters = np.zeros(n, dtype=np.int64)

    def run(self, a: int, b: int) -> None:
        """Steps a..b-1 on the recorded state and u(k-1)."""
        for i in range(a, b):
            st = self.ref.solve(self.rec.inputs[i][0], self.rec.last[i])
            self.u[i], self.wall[i], self.cpu[i] = st.u, st.wall_ns, st.cpu_ns
            self.mk_wall[i], self.mk_cpu[i] = st.make_step_wall_ns, st.make_step_cpu_ns
            self.nlpsol_ms[i], self.iters[i] = st.nlpsol_s * 1e3, st.iters

    def result(self) -> dict[str, Any]:
        return {
            "wall": self.wall,
            "cpu": self.cpu,
            "mk_wall": self.mk_wall,
            "mk_cpu": self.mk_cpu,
            "u": self.u,
            "nlpsol_ms": self.nlpsol_ms,
            "iters": self.iters,
        }


class _HilCycler:
    """hilbench's side of the ``time`` method: runs for a wall-time budget from its cursor,
    starting a fresh controller (a new pass over the recording) whenever it reaches the end;
    ``collect`` returns the passes completed since the last ``collect``, concatenated."""

    def __init__(self, scn: Scenario, solver: str, rec: RecordedInputs) -> None:
        self.scn, self.solver, self.rec = scn, solver, rec
        self.done: list[dict[str, Any]] = []
        gc.collect()  # once: a collection costs ~30 ms here, a pass at Np 20 ~100 ms
        self._fresh()

    def _fresh(self) -> None:
        self.side = _HilSide(self.scn, self.solver, self.rec)
        self.cursor = 0

    def _step(self) -> None:
        self.side.run(self.cursor, self.cursor + 1)
        self.cursor += 1
        if self.cursor == len(self.rec.inputs):
            self.done.append(self.side.result())
            self._fresh()

    def run_for(self, seconds: float) -> None:
        end = time.perf_counter() + seconds
        while time.perf_counter() < end:
            self._step()

    def collect(self) -> dict[str, Any]:
        while not self.done:  # at least one whole pass
            self._step()
        done, self.done = self.done, []
        return {
            "wall": np.concatenate([d["wall"] for d in done]),
            "cpu": np.concatenate([d["cpu"] for d in done]),
            "delta": done[-1]["delta"],
            "failures": max(int(d["failures"]) for d in done),
            "passes": len(done),
        }


def _make_pass(hil: dict[str, Any], dm: dict[str, Any]) -> Pass:
    return Pass(
        hil_wall=hil["wall"],
        hil_cpu=hil["cpu"],
        hil_delta=hil["delta"],
        hil_failures=int(hil["failures"]),
        dm_wall=dm["wall"],
        dm_cpu=dm["cpu"],
        dm_mk_wall=dm["mk_wall"],
        dm_mk_cpu=dm["mk_cpu"],
        dm_u=dm["u"],
        nlpsol_ms=dm["nlpsol_ms"],
        ipopt_iters=dm["iters"],
    )


def _worker(conn: Connection, side: str) -> None:
    """Entry of a persistent worker process: one side ("hilbench" or "do-mpc").

    Messages (parent -> worker, each answered): ``("load", scn, solver, rec)`` keeps the
    recording; ``("start",)`` builds a fresh controller / do-mpc problem (one pass);
    ``("run", a, b)`` times steps a..b-1, the controller's warm state carried over from the
    previous block; ``("result",)`` returns the pass's arrays; ``("cycle",)``,
    ``("run_for", s)``, ``("collect",)`` drive hilbench's side of the ``time`` method
    (``_HilCycler``); ``("exit",)`` ends the process.
    Errors are sent back as ``("error", traceback)``.
    """
    scn: Scenario | None = None
    solver = "daqp"
    rec: RecordedInputs | None = None
    runner: _HilSide | _DoMpcSide | None = None
    cycler: _HilCycler | None = None
    while True:
        msg = conn.recv()
        try:
            if msg[0] == "exit":
                conn.send(("ok", None))
                return
            if msg[0] == "load":
                scn, solver, rec = msg[1], msg[2], msg[3]
                runner = None
                reply: Any = None
            elif msg[0] == "start":
                if scn is None or rec is None:
                    raise RuntimeError("start before load")
                runner = None
                gc.collect()
                runner = _HilSide(scn, solver, rec) if side == "hilbench" else _DoMpcSide(scn, rec)
                reply = None
            elif msg[0] == "run":
                if runner is None:
                    raise RuntimeError("run before start")
                runner.run(msg[1], msg[2])
                reply = None
            elif msg[0] == "cycle":  # the time method (hilbench only)
                if scn is None or rec is None:
                    raise RuntimeError("cycle before load")
                cycler = _HilCycler(scn, solver, rec)
                reply = None
            elif msg[0] == "run_for":
                if cycler is None:
                    raise RuntimeError("run_for before cycle")
                cycler.run_for(float(msg[1]))
                reply = None
            elif msg[0] == "collect":
                if cycler is None:
                    raise RuntimeError("collect before cycle")
                reply = cycler.collect()
            elif msg[0] == "result":
                if runner is None:
                    raise RuntimeError("result before start")
                reply = runner.result()
            else:
                raise RuntimeError(f"unknown message {msg[0]!r}")
        except Exception:  # reported to the parent, which raises
            conn.send(("error", traceback.format_exc()))
        else:
            conn.send(("ok", reply))


class WorkerPair:
    """Two persistent spawned processes, one per side, driven block by block.

    Only one of them runs at a time (the other waits on its pipe), so each sees the machine
    the way a process that runs only its controller does, while the alternation gives both
    the same load over time.  With ``pin`` (the default, where two CPUs are allowed) each
    side has a CPU of its own, so neither finds its caches emptied by the other's block:
    unpinned, hilbench's 0.2-0.3 ms step ran ~40 % slower after each 25-step do-mpc block
    than alone (docs/benchmarks.md).  Use as a context manager; reusable across
    configurations.
    """

    SIDES = ("hilbench", "do-mpc")

    def __init__(self, pin: bool = True) -> None:
        ctx = mp.get_context("spawn")
        self._conns: dict[str, Connection] = {}
        self._procs: list[BaseProcess] = []
        cpus = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
        self.cpus: dict[str, int] = {}
        for i, side in enumerate(self.SIDES):
            parent, child = ctx.Pipe()
            proc = ctx.Process(target=_worker, args=(child, side), daemon=True)
            proc.start()
            child.close()
            if pin and len(cpus) >= len(self.SIDES) and proc.pid is not None:
                os.sched_setaffinity(proc.pid, {cpus[i]})
                self.cpus[side] = cpus[i]
            self._conns[side] = parent
            self._procs.append(proc)

    def call(self, side: str, *msg: Any) -> Any:
        """Send one message to a side and wait for its answer."""
        conn = self._conns[side]
        conn.send(msg)
        status, value = conn.recv()
        if status != "ok":
            raise RuntimeError(f"{side} worker failed:\n{value}")
        return value

    def passes(
        self, scn: Scenario, rec: RecordedInputs, solver: str, reps: int, block: int
    ) -> list[Pass]:
        """``reps`` passes; in each, blocks of ``block`` steps alternate hilbench, do-mpc."""
        for side in self.SIDES:
            self.call(side, "load", scn, solver, rec)
        n = len(rec.inputs)
        out: list[Pass] = []
        for _ in range(reps):
            for side in self.SIDES:
                self.call(side, "start")
            for a in range(0, n, block):
                b = min(n, a + block)
                for side in self.SIDES:
                    self.call(side, "run", a, b)
            out.append(_make_pass(self.call("hilbench", "result"), self.call("do-mpc", "result")))
        return out

    def time_passes(
        self, scn: Scenario, rec: RecordedInputs, solver: str, reps: int, block: int
    ) -> list[Pass]:
        """``reps`` do-mpc passes in blocks of ``block`` steps; after each block hilbench runs
        for as long as that block took (its passes back to back, fresh controller each).

        Both sides then spend the same wall time on the machine, in the same intervals, and
        each runs long enough to be warm: with blocks of equal step counts hilbench's
        25-step block lasts ~5 ms after ~125 ms idle, and its first step in a block measured
        0.9-1.0 ms against ~0.2 ms later in the block (docs/benchmarks.md)."""
        for side in self.SIDES:
            self.call(side, "load", scn, solver, rec)
        n = len(rec.inputs)
        out: list[Pass] = []
        self.call("hilbench", "cycle")
        for _ in range(reps):
            self.call("do-mpc", "start")
            for a in range(0, n, block):
                t0 = time.perf_counter()
                self.call("do-mpc", "run", a, min(n, a + block))
                self.call("hilbench", "run_for", time.perf_counter() - t0)
            out.append(_make_pass(self.call("hilbench", "collect"), self.call("do-mpc", "result")))
        return out

    def close(self) -> None:
        for side, conn in self._conns.items():
            with contextlib.suppress(OSError, EOFError, RuntimeError):
                self.call(side, "exit")
            conn.close()
        for proc in self._procs:
            proc.join(timeout=10)
            if proc.is_alive():
                proc.terminate()

    def __enter__(self) -> WorkerPair:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def step_interleaved_pass(scn: Scenario, rec: RecordedInputs, solver: str) -> Pass:
    """One pass in this process: every step, hilbench's ``step`` then do-mpc's ``make_step``."""
    hil = _HilSide(scn, solver, rec)
    dm = _DoMpcSide(scn, rec)
    gc.collect()
    for i in range(len(rec.inputs)):
        hil.run(i, i + 1)
        dm.run(i, i + 1)
    return _make_pass(hil.result(), dm.result())


def summarise_passes(passes: list[Pass]) -> dict[str, Any]:
    """Percentiles of one method (medians over its passes) and the do-mpc / hilbench ratios."""
    hw, hc = bc.summarise([p.hil_wall for p in passes]), bc.summarise([p.hil_cpu for p in passes])
    dw, dc = bc.summarise([p.dm_wall for p in passes]), bc.summarise([p.dm_cpu for p in passes])
    mw = bc.summarise([p.dm_mk_wall for p in passes])
    mc = bc.summarise([p.dm_mk_cpu for p in passes])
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
        "nlpsol_p50_ms": bc._pct(np.concatenate([p.nlpsol_ms for p in passes]), 50),
        "ipopt_iter_p50": bc._pct(np.concatenate([p.ipopt_iters for p in passes]), 50),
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
    path = bc.SCENARIOS.get(cfg.scenario, Path(cfg.scenario))
    scn: Scenario = bc.load_config(path, matched_overrides(cfg.np), steps=cfg.steps)
    scn = bc.with_solver(scn, cfg.solver)
    full = bc.record(scn)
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
    du_max = bc.fresh_controller(scn).du_max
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
        "hilbench_iter_p50": bc._pct(full.iterations, 50),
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
    path: Path, cfg: CompareConfig, rec: bc.Recording, u_dm: npt.NDArray[np.float64]
) -> float:
    """Max |u0 difference| between do-mpc and hilbench's QP solved to OSQP eps 1e-8, rad.

    The verification controller is given the recorded command history before every step, so
    that it linearises at the same u(k-1) as do-mpc did.
    """
    scn = bc.load_config(path, {**matched_overrides(cfg.np), **TIGHT_OSQP}, steps=cfg.steps)
    ctrl = bc.fresh_controller(scn)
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
    p.add_argument("--scenarios", nargs="+", default=list(bc.SCENARIOS), help="names or paths")
    p.add_argument("--np", nargs="+", type=int, default=list(bc.DEFAULT_NP), dest="nps")
    p.add_argument("--reps", type=int, default=1, help="passes per configuration and method")
    p.add_argument("--steps", type=int, default=None, help="cap the run length (periods)")
    p.add_argument("--tol", type=float, default=DEFAULT_TOL_RAD, help="max |u0| difference, rad")
    p.add_argument(
        "--solver",
        choices=bc.SOLVERS,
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
            "environment": {**bc.environment(), **ver},
            "block_cpus": pinned,
            "rows": rows,
        }
        args.json.write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
