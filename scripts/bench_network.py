"""Speed of ``hilbench sim`` with the bus's own timing and a 60 % restbus, against timing off.

    .venv/bin/python scripts/bench_network.py [--reps N] [--load L] [--duration-s S] [--profile]

Runs the paper scenario (scenarios/paper-dlc-120.yaml) in process: timing off (today's sim),
then ``bus.timing: {}`` (the DBC's 500 kbit/s / 2 Mbit/s) with the scenario's own synthetic
restbus, ``bus.restbus: [{kind: load, load: L}]`` (16 periodic 8-byte messages 0x600-0x7EF,
one sender each: hilbench/network/restbus_load.py).  Each is run ``--reps`` times alternately;
the figure is the best x real time (simulated seconds per second), by wall clock and by the
process's CPU time; the ratio off / on is printed beside.  The target is 30x real time or
faster with timing on.  The machine's load average is printed first: on a shared machine the
wall figures are low and noisy, the CPU-time ratio less so.  ``--profile``: a cProfile of one
timing-on run instead (the 25 costliest functions by own time).
Results: docs/network.md.
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import time
from pathlib import Path
from typing import Any

from hilbench.scenario import load_scenario
from hilbench.sim.runner import simulate

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "scenarios" / "paper-dlc-120.yaml"


def _scenario(on: bool, load: float, duration_s: float) -> Any:
    over: dict[str, object] = {"duration_s": duration_s}
    if on:
        over["bus"] = {"timing": {}, "restbus": [{"kind": "load", "load": load}]}
    return load_scenario(PAPER, overrides=over)


def _run(on: bool, load: float, duration_s: float) -> tuple[float, float, dict[str, object]]:
    scn = _scenario(on, load, duration_s)
    w0, c0 = time.perf_counter(), time.process_time()
    res = simulate(scn, base_dir=PAPER.parent, include_timing=False)
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    sim_s = res.steps * scn.ts_s
    return sim_s / wall, sim_s / cpu, res.metrics


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--load", type=float, default=0.6)
    ap.add_argument("--duration-s", type=float, default=10.0)
    ap.add_argument("--profile", action="store_true", help="profile one timing-on run")
    args = ap.parse_args()
    if args.profile:
        _run(True, args.load, 0.5)  # warm
        scn = _scenario(True, args.load, args.duration_s)
        prof = cProfile.Profile()
        prof.runcall(simulate, scn, base_dir=PAPER.parent, include_timing=False)
        pstats.Stats(prof).sort_stats("tottime").print_stats(25)
        return
    load1, load5, _ = os.getloadavg()
    print(
        f"machine: {os.cpu_count()} CPUs, load average {load1:.2f} (1 min) {load5:.2f} (5 min)"
        + (" -- SHARED: wall figures are low and noisy" if load1 > 1.0 else "")
    )
    _run(False, args.load, 0.5)  # warm: imports, compiled kernels
    best = {"off": [0.0, 0.0], "on": [0.0, 0.0]}
    net: dict[str, Any] = {}
    for _ in range(args.reps):
        for name in ("off", "on"):
            wall, cpu, metrics = _run(name == "on", args.load, args.duration_s)
            best[name] = [max(best[name][0], wall), max(best[name][1], cpu)]
            if name == "on":
                net = dict(metrics["network"])  # type: ignore[call-overload]
    load = net["load"]
    print(
        f"timing on: {net['frames']} frames ({net['restbus_frames']} restbus), "
        f"bus load mean {load['mean']:.3f} max {load['max']:.3f}"
    )
    for i, clock in enumerate(("wall", "cpu")):
        off, on = best["off"][i], best["on"][i]
        print(
            f"{clock:4s}: timing off {off:6.1f}x real time, timing on + {args.load:.0%} restbus "
            f"{on:6.1f}x real time, ratio off/on {off / on:.2f}"
            + ("  (target >= 30x: met)" if on >= 30 else "  (target >= 30x: NOT met)")
        )


if __name__ == "__main__":
    main()
