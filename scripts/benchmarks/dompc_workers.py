"""The two timed sides of the do-mpc comparison (hilbench's controller and do-mpc) and the pair
of worker processes that run them in alternating blocks (docs/benchmarks.md)."""

from __future__ import annotations

import contextlib
import gc
import multiprocessing as mp
import os
import time
import traceback
from dataclasses import dataclass
from multiprocessing.connection import Connection
from multiprocessing.process import BaseProcess
from typing import Any

import numpy as np
import numpy.typing as npt

from benchmarks.dompc_reference import DEFAULT_BLOCK, DEFAULT_TOL_RAD, METHODS, DoMpcReference
from benchmarks.replay import fresh_controller, with_solver
from hilbench.delay.types import DelayFeedback
from hilbench.scenario import Scenario
from hilbench.vehicle.state import VehicleState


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
        self.ctrl = fresh_controller(with_solver(scn, solver))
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
        self.ref = DoMpcReference(fresh_controller(scn), np_, nc)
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
