"""Benchmark the CAN bench: lockstep throughput and realtime timing (prints its figures).

    .venv/bin/python scripts/bench_bus.py                 # both parts
    .venv/bin/python scripts/bench_bus.py --part lockstep --reps 5
    .venv/bin/python scripts/bench_bus.py --part realtime --seconds 60

Lockstep: simulated seconds per wall second of the paper's scenario on ``virtual`` and
``udp-netns`` (targets >= 10x and >= 5x real time); both the run phase (start to STOP) and
the whole command (start-up and log decoding included), median of ``--reps`` runs (seeds
0..reps-1), next to the ceiling: ``hilbench sim`` (no bus) on the same scenario.  Realtime:
``--seconds`` at Ts 0.02 s on ``udp-netns``, three processes: deadline misses per node and the
gateway's release error (actual minus intended release time) p50/p99 (targets: no misses,
p99 < 0.5 ms), ``--rt-reps`` runs (the verdict is the median run's).  The 1/5/15-minute load
averages are printed before and after each part: the machine may be shared.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from hilbench.bus.netns import netns_available
from hilbench.nodes import run_bench
from hilbench.scenario import load_scenario
from hilbench.sim.runner import simulate

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "scenarios" / "paper-dlc-120.yaml"


def lockstep(interface: str, reps: int) -> dict[str, Any]:
    runs = []
    for i in range(reps):
        scn = load_scenario(PAPER, overrides={"seed": i})
        with tempfile.TemporaryDirectory() as tmp:
            r = run_bench(scn, out_dir=Path(tmp), base_dir=PAPER.parent, interface=interface)
        sim_s = int(r.metrics["samples"]) * scn.ts_s  # type: ignore[call-overload]
        run_s = float(r.node_stats["plant"]["run_wall_s"])
        runs.append((sim_s / run_s, sim_s / r.wall_s))
    return {
        "interface": interface,
        "reps": reps,
        "speed_run_median": statistics.median(a for a, _ in runs),
        "speed_run_min": min(a for a, _ in runs),
        "speed_total_median": statistics.median(b for _, b in runs),
    }


def load() -> str:
    """The load averages, e.g. ``load 0.31 0.52 0.60``."""
    return "load " + " ".join(f"{x:.2f}" for x in os.getloadavg())


def ceiling(reps: int) -> float:
    """Median simulated seconds per wall second of ``hilbench sim`` (no bus) on the scenario."""
    speeds = []
    for i in range(reps):
        scn = load_scenario(PAPER, overrides={"seed": i})
        t = time.perf_counter()
        r = simulate(scn, base_dir=PAPER.parent, include_timing=False)
        speeds.append(r.steps * scn.ts_s / (time.perf_counter() - t))
    return statistics.median(speeds)


def realtime(seconds: float) -> dict[str, Any]:
    scn = load_scenario(
        PAPER,
        overrides={
            "clock.mode": "realtime",
            "duration_s": seconds,
            "track.run_out_m": 40.0 * seconds + 100.0,
        },
    )
    with tempfile.TemporaryDirectory() as tmp:
        r = run_bench(scn, out_dir=Path(tmp), base_dir=PAPER.parent, interface="udp-netns")
    nodes = r.metrics["bus"]["nodes"]  # type: ignore[index]
    return {
        "seconds": seconds,
        "samples": r.metrics["samples"],
        "deadline_misses": {k: v.get("deadline_misses") for k, v in nodes.items()},
        "release_error_ms": nodes["gateway"].get("release_error_ms"),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", choices=("lockstep", "realtime", "all"), default="all")
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--rt-reps", type=int, default=1)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    ok, why = netns_available()
    out: dict[str, Any] = {}
    if args.part in ("lockstep", "all"):
        print(f"lockstep: {load()}")
        sim = ceiling(args.reps)
        print(f"ceiling  hilbench sim (no bus) {sim:6.1f}x real time")
        out["sim-ceiling"] = sim
        targets = {"virtual": 10.0, "udp-netns": 5.0}
        for iface in ["virtual", "udp-netns"] if ok else ["virtual"]:
            res = lockstep(iface, args.reps)
            verdict = "PASS" if res["speed_run_median"] >= targets[iface] else "FAIL"
            print(
                f"lockstep {iface:10s} run phase {res['speed_run_median']:6.1f}x real time "
                f"(median of {args.reps}, min {res['speed_run_min']:.1f}x; whole command "
                f"{res['speed_total_median']:.1f}x) target >= {targets[iface]:g}x {verdict}"
            )
            out[f"lockstep-{iface}"] = res
        if not ok:
            print(f"udp-netns skipped: {why}")
        print(f"lockstep done: {load()}")
    if args.part in ("realtime", "all"):
        if not ok:
            print(f"realtime skipped: {why}")
        else:
            runs = []
            for _ in range(args.rt_reps):
                print(f"realtime: {load()}")
                res = realtime(args.seconds)
                res["load_after"] = os.getloadavg()
                rel = res["release_error_ms"] or {}
                misses = sum(int(v or 0) for v in res["deadline_misses"].values())
                res["verdict"] = misses == 0 and rel.get("p99", 1e9) < 0.5
                print(
                    f"realtime udp-netns {args.seconds:g} s: deadline misses "
                    f"{res['deadline_misses']}; release error p50 "
                    f"{rel.get('p50', float('nan')):.3f} ms p99 {rel.get('p99', float('nan')):.3f}"
                    f" ms max {rel.get('max', float('nan')):.3f} ms: "
                    f"{'PASS' if res['verdict'] else 'FAIL'} ({load()})"
                )
                runs.append(res)
            med = sorted(runs, key=lambda r: (r["release_error_ms"] or {}).get("p99", 1e9))
            verdict = med[len(med) // 2]["verdict"]
            if args.rt_reps > 1:
                print(f"realtime median run: {'PASS' if verdict else 'FAIL'}")
            out["realtime"] = runs
    if args.json is not None:
        args.json.write_text(json.dumps(out, indent=2, sort_keys=True))


if __name__ == "__main__":
    main()
