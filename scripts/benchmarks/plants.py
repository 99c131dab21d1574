"""Per-period cost of each plant kind, and the integration step of ``commonroad-mb``.

    .venv/bin/python scripts/bench_plants.py [--periods N] [--accuracy-s S]

Each plant holds a steering sine (0.03 rad, 0.5 Hz, the DLC's scale) and is advanced one
20 ms period at a time, as the SBW/plant core does with one cycle start per period; the
figure is wall time per period (median of 3 repetitions).  For ``commonroad-mb`` it also
prints the end-state error of RK4 at 1, 2, 5 and 10 ms against RK4 at 0.25 ms over the same
manoeuvre (3 s), and the cost of scipy's adaptive LSODA / RK45 (rtol 1e-6) per period.
The FMU row needs fmpy and pythonfmu (it builds the test FMU of tests/plant into a
temporary directory).  Results: docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import math
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from benchmarks import ROOT
from hilbench.plant import Plant, Pose
from hilbench.plant.commonroad import CommonRoadMbPlant
from hilbench.scenario import Scenario
from hilbench.scenario.model import PlantConfig
from hilbench.vehicle import VehicleParams, VehiclePlant

TS = 0.02
POSE = Pose(x=0.0, y=0.0, psi=0.0, vx=120.0 / 3.6)


def _target(k: int) -> float:
    return 0.03 * math.sin(2.0 * math.pi * 0.5 * k * TS)


def _per_period_ms(make: Any, periods: int) -> float:
    runs = []
    for _ in range(3):
        plant: Plant = make()
        t0 = time.perf_counter()
        for k in range(periods):
            plant.advance(_target(k), TS)
        runs.append((time.perf_counter() - t0) / periods * 1e3)
        plant.close()
    return statistics.median(runs)


def _fmu_maker(tmp: Path) -> Any:
    try:
        from pythonfmu.builder import FmuBuilder

        from hilbench.plant.fmu import FmuPlant
    except ImportError:
        return None
    slave = ROOT / "tests" / "plant" / "singletrack_slave.py"
    fmu = Path(FmuBuilder.build_FMU(slave, dest=tmp / "SingleTrack.fmu"))
    outs = {q: q for q in ("x", "y", "psi", "vx", "vy")} | {"yaw_rate": "r"}
    cfg = PlantConfig.model_validate(
        {
            "kind": "fmu",
            "fmu_file": fmu.name,
            "inputs": {"steer_angle": "delta_cmd"},
            "outputs": outs | {"steer_angle": "delta", "steer_rate": "delta_rate", "ay": "ay"},
            "start": {"x": "x0", "y": "y0", "psi": "psi0", "vx": "vx0"},
        }
    )
    return lambda: FmuPlant(fmu, cfg, pose=POSE)


def _mb_accuracy(params: VehicleParams, seconds: float) -> None:
    n = round(seconds / TS)

    def run(dt: float) -> tuple[float, float, float]:
        p = CommonRoadMbPlant(params, dt=dt, pose=POSE)
        for k in range(n):
            p.advance(_target(k), TS)
        s = p.state
        return s.y, s.psi, s.r

    ref = run(0.00025)
    print(f"commonroad-mb RK4 end-state error after {seconds:g} s (reference: RK4 at 0.25 ms):")
    for dt in (0.001, 0.002, 0.005, 0.01):
        try:
            y, psi, r = run(dt)
            print(
                f"  dt {dt * 1e3:4.1f} ms: |dy| {abs(y - ref[0]):.2e} m, "
                f"|dpsi| {abs(psi - ref[1]):.2e} rad, |dr| {abs(r - ref[2]):.2e} rad/s"
            )
        except (OverflowError, ValueError, ZeroDivisionError) as exc:
            print(f"  dt {dt * 1e3:4.1f} ms: diverged ({exc})")


def _mb_scipy(params: VehicleParams, periods: int) -> None:
    from scipy.integrate import solve_ivp

    for method in ("LSODA", "RK45"):
        p = CommonRoadMbPlant(params, dt=0.001, pose=POSE)
        s = list(p._x)
        t0 = time.perf_counter()
        for k in range(periods):
            target = max(-p._delta_max, min(p._delta_max, _target(k)))
            sol = solve_ivp(
                lambda _t, x, u=target, plant=p: plant._rhs(list(x), u),
                (k * TS, (k + 1) * TS),
                s,
                method=method,
                rtol=1e-6,
                atol=1e-8,
            )
            s = list(sol.y[:, -1])
        ms = (time.perf_counter() - t0) / periods * 1e3
        print(f"  scipy {method} (rtol 1e-6) per 20 ms period: {ms:.2f} ms")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--periods", type=int, default=100)
    ap.add_argument("--accuracy-s", type=float, default=3.0, help="length of the accuracy run")
    args = ap.parse_args(argv)
    params = VehicleParams.from_config(Scenario().vehicle)
    print(f"per 20 ms period (wall ms, median of 3 x {args.periods} periods):")
    rows: list[tuple[str, Any]] = [
        ("single-track (RK4 1 ms)", lambda: _single_track(params)),
        ("commonroad-mb (RK4 1 ms)", lambda: CommonRoadMbPlant(params, dt=0.001, pose=POSE)),
        ("commonroad-mb (RK4 2 ms)", lambda: CommonRoadMbPlant(params, dt=0.002, pose=POSE)),
    ]
    with tempfile.TemporaryDirectory() as tmp:
        fmu = _fmu_maker(Path(tmp))
        if fmu is not None:
            rows.insert(1, ("fmu: test FMU (single-track, 1 ms steps)", fmu))
        for name, make in rows:
            print(f"  {name:44s} {_per_period_ms(make, args.periods):7.3f} ms")
    _mb_scipy(params, max(10, args.periods // 4))
    _mb_accuracy(params, args.accuracy_s)


def _single_track(params: VehicleParams) -> VehiclePlant:
    p = VehiclePlant(params, dt=0.001, vx_target=POSE.vx)
    p.reset(x=POSE.x)
    return p


if __name__ == "__main__":
    main()
