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

Usage::

    .venv/bin/python scripts/bench_dompc.py --json dompc.json
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_controllers as bc

from hilbench.control.model import NX, continuous_jacobian, discretise
from hilbench.control.predictive import PredictiveController
from hilbench.scenario import Scenario
from hilbench.vehicle.state import VehicleState

#: hilbench must be at least this many times faster (p50 step time ratio)
TARGET_RATIO = 20.0
#: the first inputs of do-mpc and of hilbench's QP solved to a tight OSQP tolerance must agree
#: to this (rad); at the shipped tolerance (eps 1e-4 on the scaled QP) they differ by up to
#: ~1e-2 rad at Np 80, which is OSQP's accuracy, not a different problem (docs/benchmarks.md)
DEFAULT_TOL_RAD = 1e-4
#: OSQP settings of the verification solve (untimed)
TIGHT_OSQP: dict[str, object] = {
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

    def solve(self, state: VehicleState, last: float) -> tuple[float, int, int, float, int]:
        """One step: u(k) rad, make_step wall and thread-CPU ns, nlpsol wall s, IPOPT iters."""
        x = state_vector(state)
        a, b, c = continuous_jacobian(self.ctrl.params, x, last)
        model = discretise(a, b, c, self.ctrl.ts)
        self._p["_p", 0, "ad"] = model.ad
        self._p["_p", 0, "bd"] = model.bd.reshape(NX, 1)
        self._p["_p", 0, "cd"] = model.cd.reshape(NX, 1)
        psi_ref, y_ref = references(self.ctrl, state, self.np)
        # stage k's cost is on x(k): k = 0 is a constant, k = Np is the terminal cost
        for k in range(self.np + 1):
            j = max(k, 1) - 1
            self._tvp["_tvp", k, "psi_ref"] = psi_ref[j]
            self._tvp["_tvp", k, "y_ref"] = y_ref[j]
        x0 = np.append(x, last).reshape(-1, 1)
        if not self._started:
            self.mpc.x0 = x0
            self.mpc.set_initial_guess()
            self._started = True
        w0 = time.perf_counter_ns()
        c0 = time.thread_time_ns()
        du0 = self.mpc.make_step(x0)
        c1 = time.thread_time_ns()
        wall = time.perf_counter_ns() - w0
        stats = self.mpc.solver_stats
        if not stats.get("success", False):
            raise RuntimeError(f"IPOPT: {stats.get('return_status')}")
        u = last + float(np.ravel(du0)[0])
        return u, wall, c1 - c0, self.solver_s, int(stats.get("iter_count", -1))


@dataclass(frozen=True)
class CompareConfig:
    scenario: str
    np: int
    reps: int = 1
    steps: int | None = None
    tol_rad: float = DEFAULT_TOL_RAD
    solver: str = "osqp"  # hilbench's QP backend in the timed passes


def compare(cfg: CompareConfig) -> dict[str, Any]:
    """Record the matched MPC's closed loop, then replay it through hilbench and do-mpc.

    Each pass builds a fresh hilbench controller and a fresh do-mpc problem and, for every
    recorded step, times hilbench's ``step`` and then do-mpc's ``make_step`` on the same state
    and u(k-1): both see the same machine load.  Percentiles are medians over the passes.
    """
    path = bc.SCENARIOS.get(cfg.scenario, Path(cfg.scenario))
    scn: Scenario = bc.load_config(path, matched_overrides(cfg.np), steps=cfg.steps)
    rec = bc.record(scn)
    n = len(rec.inputs)
    hil, dm = bc.Timings(), bc.Timings()
    solver_ms: list[float] = []
    iters: list[int] = []
    diffs = np.zeros(n)
    u_dm = np.zeros(n)
    hil_failures = 0
    for _ in range(cfg.reps):
        with bc.qp_backend(cfg.solver):
            ctrl = bc.fresh_controller(scn)
        ref = DoMpcReference(bc.fresh_controller(scn), scn.controller.np, scn.controller.nc)
        hw, hc, dw, dc = (np.empty(n, dtype=np.int64) for _ in range(4))
        for i, ((state, fb), last, delta) in enumerate(
            zip(rec.inputs, rec.last, rec.deltas, strict=True)
        ):
            w0 = time.perf_counter_ns()
            c0 = time.thread_time_ns()
            out = ctrl.step(state, fb)
            hc[i] = time.thread_time_ns() - c0
            hw[i] = time.perf_counter_ns() - w0
            hil.replay_max_diff_rad = max(hil.replay_max_diff_rad, abs(out.delta - delta))
            hil_failures += out.failed
            u, dw[i], dc[i], nlp_s, it = ref.solve(state, last)
            solver_ms.append(nlp_s * 1e3)
            iters.append(it)
            diffs[i] = max(diffs[i], abs(u - delta))
            u_dm[i] = u
        hil.wall.append(hw)
        hil.cpu.append(hc)
        dm.wall.append(dw)
        dm.cpu.append(dc)
    hw_s, hc_s = bc.summarise(hil.wall), bc.summarise(hil.cpu)
    dw_s, dc_s = bc.summarise(dm.wall), bc.summarise(dm.cpu)
    ratio = dw_s["p50_ms"] / hw_s["p50_ms"]
    max_diff = float(np.max(diffs)) if n else 0.0
    tight_diff = verify_tight(path, cfg, rec, u_dm)
    du_max = bc.fresh_controller(scn).du_max
    return {
        "scenario": cfg.scenario,
        "solver": cfg.solver,
        "np": scn.controller.np,
        "nc": scn.controller.nc,
        "steps": n,
        "reps": cfg.reps,
        "hilbench": {"wall": hw_s, "cpu": hc_s},
        "dompc": {"wall": dw_s, "cpu": dc_s},
        "hilbench_p50_ms": hw_s["p50_ms"],
        "hilbench_p99_ms": hw_s["p99_ms"],
        "hilbench_iter_p50": bc._pct(rec.iterations, 50),
        "dompc_p50_ms": dw_s["p50_ms"],
        "dompc_p99_ms": dw_s["p99_ms"],
        "nlpsol_p50_ms": bc._pct(solver_ms, 50),
        "ipopt_iter_p50": bc._pct(iters, 50),
        "ratio_p50": ratio,
        "ratio_p99": dw_s["p99_ms"] / hw_s["p99_ms"],
        "ratio_cpu_p50": dc_s["p50_ms"] / hc_s["p50_ms"],
        "max_abs_u_rad": float(np.max(np.abs(rec.deltas))) if n else 0.0,
        "max_u0_diff_rad": max_diff,
        "max_u0_diff_rel_du_max": max_diff / du_max,
        "max_u0_diff_tight_rad": tight_diff,
        "hilbench_failures": hil_failures // max(1, cfg.reps),
        "replay_max_diff_rad": hil.replay_max_diff_rad,
        "same_problem": "PASS" if tight_diff < cfg.tol_rad else "FAIL",
        "speed_verdict": "PASS" if ratio >= TARGET_RATIO else "FAIL",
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
    head = (
        f"{'scenario':<17} {'Np':>2} {'Nc':>2} {'steps':>5} {'hil p50':>7} {'hil p99':>7} "
        f"{'dm p50':>7} {'dm p99':>7} {'nlpsol':>7} {'ipopt it':>8} {'ratio':>5} "
        f"{'cpu ratio':>9} {'|du0| shipped':>13} {'|du0| tight':>11}  same / >=20x"
    )
    lines = [
        "ms per step, wall clock (medians over passes); dm: do-mpc make_step; nlpsol: its "
        "CasADi/IPOPT call; ratio: dm p50 / hil p50; |du0|: max first-input difference to "
        "do-mpc, rad, with hilbench's shipped OSQP tolerance and with eps 1e-8 (same: tight "
        f"< {DEFAULT_TOL_RAD:g})",
        head,
        "-" * len(head),
    ]
    for r in rows:
        lines.append(
            f"{r['scenario']:<17} {r['np']:>2} {r['nc']:>2} {r['steps']:>5} "
            f"{r['hilbench_p50_ms']:>7.3f} {r['hilbench_p99_ms']:>7.3f} "
            f"{r['dompc_p50_ms']:>7.2f} {r['dompc_p99_ms']:>7.2f} {r['nlpsol_p50_ms']:>7.2f} "
            f"{r['ipopt_iter_p50']:>8.0f} {r['ratio_p50']:>5.1f} {r['ratio_cpu_p50']:>9.1f} "
            f"{r['max_u0_diff_rad']:>13.2e} {r['max_u0_diff_tight_rad']:>11.2e}  "
            f"{r['same_problem']} / {r['speed_verdict']}"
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
    p.add_argument("--reps", type=int, default=1, help="interleaved passes per configuration")
    p.add_argument("--steps", type=int, default=None, help="cap the run length (periods)")
    p.add_argument("--tol", type=float, default=DEFAULT_TOL_RAD, help="max |u0| difference, rad")
    p.add_argument(
        "--solver",
        choices=bc.SOLVERS,
        default="osqp",
        help="hilbench's QP backend in the timed passes (the tight check stays OSQP)",
    )
    p.add_argument("--json", type=Path, default=None)
    args = p.parse_args(argv)
    t0 = time.perf_counter()
    rows = [
        compare(
            CompareConfig(
                scenario=s,
                np=n,
                reps=args.reps,
                steps=args.steps,
                tol_rad=args.tol,
                solver=args.solver,
            )
        )
        for s in args.scenarios
        for n in args.nps
    ]
    ver = versions()
    print(
        f"do-mpc {ver['do_mpc']}, CasADi {ver['casadi']} (IPOPT, MUMPS); hilbench QP: "
        f"{args.solver}; times in ms per step"
    )
    print(format_table(rows))
    print(f"\n{len(rows)} configurations in {time.perf_counter() - t0:.0f} s")
    if args.json is not None:
        doc = {"environment": {**bc.environment(), **ver}, "rows": rows}
        args.json.write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
