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
p99 < 0.5 ms), ``--rt-reps`` runs (the verdict is the median run's).  Before each realtime
run, a timer probe of the same length without the bench measures the machine's own wake-up
lateness (the floor any node meets), a stall probe (an unpreemptable busy loop) the time the
virtual CPU did not run at all; each reports the hypervisor's steal time.  Every realtime run
also carries the bench's own stall probe (hilbench.realtime) and prints each node's costs per
period (work: thread CPU of its step; wait; wake-up lateness; the VCU's step wall time) and
the attribution of every miss; ``--rt-no-probes`` skips the standalone probes (a 10-minute
run: ``--part realtime --seconds 600 --rt-speed-kmh 55 --rt-no-probes``).  The
1/5/15-minute load averages are printed before and after each part: the machine may be shared.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import statistics
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from benchmarks import ROOT
from hilbench.bus.netns import netns_available
from hilbench.nodes import run_bench
from hilbench.scenario import load_scenario
from hilbench.sim.runner import simulate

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


def steal_s() -> float:
    """CPU time the hypervisor gave to others while this VM wanted it (all CPUs), s."""
    try:
        with open("/proc/stat", encoding="ascii") as f:
            fields = f.readline().split()
        return int(fields[8]) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return float("nan")


MISS_MS = 2.0
"""The bench's miss threshold: 10 % of the 20 ms period (hilbench/nodes/plant.py)."""


def _probe_thread(name: str, body: Callable[[], None], *, pin: bool = False) -> dict[str, Any]:
    """Run ``body`` in a thread of its own at SCHED_FIFO 80 where allowed (pinned to the last
    CPU with ``pin``), this process's gc off; what it got, and the steal time meanwhile."""
    info: dict[str, Any] = {}

    def run() -> None:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(80))
            info["sched"] = "SCHED_FIFO 80"
        except (OSError, AttributeError):
            info["sched"] = "SCHED_OTHER"
        if pin and hasattr(os, "sched_setaffinity"):
            cpu = max(os.sched_getaffinity(0))
            os.sched_setaffinity(0, {cpu})
            info["cpu"] = cpu
        body()

    st0 = steal_s()
    gc_was = gc.isenabled()
    gc.disable()
    try:
        t = threading.Thread(target=run, name=name)
        t.start()
        t.join()
    finally:
        if gc_was:
            gc.enable()
    info["steal_s"] = steal_s() - st0
    return info


def timer_probe(seconds: float, period_s: float = 0.005, spin_s: float = 0.001) -> dict[str, Any]:
    """The machine's own timer floor, no bench: one thread wakes every ``period_s`` at an
    absolute deadline with the nodes' hybrid wait (sleep, then poll the last ``spin_s``), at
    the gateway's SCHED_FIFO priority where allowed, gc off.  How late each wake-up is shows
    what the host alone does to a deadline; a wake-up later than :data:`MISS_MS` is what the
    bench would count as a miss."""
    late: list[float] = []

    def body() -> None:
        clock = time.monotonic
        deadline = clock() + period_s
        end = deadline + seconds
        while deadline < end:
            left = deadline - clock()
            if left > spin_s:
                time.sleep(left - spin_s)
            while clock() < deadline:
                pass
            late.append(clock() - deadline)
            deadline += period_s

    info = _probe_thread("timer-probe", body)
    ms = sorted(1e3 * x for x in late)
    n = len(ms)
    return {
        "seconds": seconds,
        "period_ms": 1e3 * period_s,
        **info,
        "wakeups": n,
        "late_ms": {"p50": ms[n // 2], "p99": ms[int(0.99 * (n - 1))], "max": ms[-1]},
        "late_over_miss": sum(1 for x in ms if x > MISS_MS),
    }


def stall_probe(seconds: float) -> dict[str, Any]:
    """Gaps in a busy loop that nothing on this kernel can preempt: one thread at SCHED_FIFO
    80 pinned to one CPU reads the clock in a loop (0.8 s spinning, 0.2 s asleep, so the
    kernel's RT throttling never cuts in) and records every gap between two reads longer
    than 0.5 ms.  A gap here is time the virtual CPU did not run at all (interrupts take
    microseconds): what no scheduling choice of the bench can avoid."""
    gaps: list[float] = []
    spun = 0.0

    def body() -> None:
        nonlocal spun
        clock = time.monotonic
        end = clock() + seconds
        while clock() < end:
            t0 = last = clock()
            stop = t0 + 0.8
            while last < stop:
                now = clock()
                if now - last > 0.0005:
                    gaps.append(now - last)
                last = now
            spun += last - t0
            time.sleep(0.2)

    info = _probe_thread("stall-probe", body, pin=True)
    ms = sorted(1e3 * g for g in gaps)
    return {
        **info,
        "spun_s": spun,
        "gaps_over_0_5ms": len(ms),
        "gaps_over_miss": sum(1 for g in ms if g > MISS_MS),
        "largest_ms": ms[-5:],
    }


def realtime(seconds: float, speed_kmh: float | None = None) -> dict[str, Any]:
    """One realtime run on udp-netns (dilation 1, the stall probe beside it): deadline misses
    attributed, the gateway's release error and every node's per-period costs."""
    kmh = speed_kmh if speed_kmh is not None else 120.0
    over: dict[str, object] = {
        "clock.mode": "realtime",
        "duration_s": seconds,
        "speed_kmh": kmh,
        "track.run_out_m": min(10000.0, kmh / 3.6 * seconds + 100.0),
    }
    scn = load_scenario(PAPER, overrides=over)
    st0 = steal_s()
    with tempfile.TemporaryDirectory() as tmp:
        r = run_bench(
            scn,
            out_dir=Path(tmp),
            base_dir=PAPER.parent,
            interface="udp-netns",
            ready_timeout_s=600.0,  # a loaded host starts the nodes slowly
        )
    nodes = r.metrics["bus"]["nodes"]  # type: ignore[index]
    rt = r.metrics["realtime"]
    assert isinstance(rt, dict)
    return {
        "seconds": seconds,
        "speed_kmh": kmh,
        "steal_s": steal_s() - st0,
        "samples": r.metrics["samples"],
        "deadline_misses": {k: v.get("deadline_misses") for k, v in nodes.items()},
        "release_error_ms": nodes["gateway"].get("release_error_ms"),
        "costs_ms": {k: v.get("costs_ms") for k, v in nodes.items() if v.get("costs_ms")},
        "attribution": {k: v for k, v in rt.items() if k != "probe"},
        "probe": rt.get("probe"),
    }


def print_costs(res: dict[str, Any]) -> None:
    """Per node and period: work (thread CPU of the step), wait, wake-up lateness, step wall."""
    for node, costs in sorted(res["costs_ms"].items()):
        parts = [
            f"{name} p50 {c['p50']:.3f} p99 {c['p99']:.3f} max {c['max']:.3f}"
            for name, c in sorted(costs.items())
        ]
        print(f"  {node:8s} ms per period: " + "; ".join(parts))
    att = res["attribution"]
    print(
        f"  misses {att['misses']}: host stalls {att['host_stalls']}, bench overruns "
        f"{att['bench_overruns']}, other {att['other']}, unrecorded {att['unrecorded']} -> "
        f"{att['verdict']}"
    )
    for cpu, p in sorted((res["probe"] or {}).get("cpus", {}).items()):
        print(
            f"  probe CPU {cpu} ({p['sched']}): {p['gaps']} gaps, longest "
            f"{p['max_gap_ms']:.1f} ms, stalled {p['stalled_ms']:.1f} ms in all"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", choices=("lockstep", "realtime", "all"), default="all")
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--rt-reps", type=int, default=1)
    ap.add_argument(
        "--rt-speed-kmh",
        type=float,
        default=None,
        help="realtime run's speed (default 120; a long run needs a lower one to fit the "
        "track's run-out of at most 10 km)",
    )
    ap.add_argument("--rt-no-probes", action="store_true", help="skip the standalone probes")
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
            probes = []
            for _ in range(args.rt_reps):
                if args.rt_no_probes:
                    res = realtime(args.seconds, args.rt_speed_kmh)
                    res["load_after"] = os.getloadavg()
                    print(f"realtime udp-netns {args.seconds:g} s ({load()}):")
                    print_costs(res)
                    rel = res["release_error_ms"] or {}
                    res["verdict"] = res["attribution"]["bench_overruns"] == 0
                    print(
                        f"  gateway release error p50 {rel.get('p50', float('nan')):.3f} ms p99 "
                        f"{rel.get('p99', float('nan')):.3f} ms; bench overruns "
                        f"{res['attribution']['bench_overruns']} (target 0): "
                        f"{'PASS' if res['verdict'] else 'FAIL'}"
                    )
                    runs.append(res)
                    continue
                print(f"timer probe: {load()}")
                pr = timer_probe(args.seconds)
                probes.append(pr)
                print(
                    f"timer probe {args.seconds:g} s, no bench ({pr['sched']}, a wake-up every "
                    f"{pr['period_ms']:g} ms): late p50 {pr['late_ms']['p50']:.3f} ms p99 "
                    f"{pr['late_ms']['p99']:.3f} ms max {pr['late_ms']['max']:.3f} ms; "
                    f"{pr['late_over_miss']} of {pr['wakeups']} later than {MISS_MS:g} ms; "
                    f"steal {pr['steal_s']:.2f} s"
                )
                sp = stall_probe(args.seconds)
                probes[-1]["stall"] = sp
                print(
                    f"stall probe {sp['spun_s']:.0f} s spinning ({sp['sched']}, CPU "
                    f"{sp.get('cpu', '?')}): {sp['gaps_over_0_5ms']} gaps > 0.5 ms, "
                    f"{sp['gaps_over_miss']} > {MISS_MS:g} ms, largest "
                    f"{', '.join(f'{g:.2f}' for g in sp['largest_ms'])} ms; steal "
                    f"{sp['steal_s']:.2f} s"
                )
                print(f"realtime: {load()}")
                res = realtime(args.seconds, args.rt_speed_kmh)
                res["load_after"] = os.getloadavg()
                print_costs(res)
                rel = res["release_error_ms"] or {}
                misses = sum(int(v or 0) for v in res["deadline_misses"].values())
                res["verdict"] = misses == 0 and rel.get("p99", 1e9) < 0.5
                print(
                    f"realtime udp-netns {args.seconds:g} s: deadline misses "
                    f"{res['deadline_misses']}; release error p50 "
                    f"{rel.get('p50', float('nan')):.3f} ms p99 {rel.get('p99', float('nan')):.3f}"
                    f" ms max {rel.get('max', float('nan')):.3f} ms; steal "
                    f"{res['steal_s']:.2f} s: {'PASS' if res['verdict'] else 'FAIL'} ({load()})"
                )
                runs.append(res)
            med = sorted(runs, key=lambda r: (r["release_error_ms"] or {}).get("p99", 1e9))
            verdict = med[len(med) // 2]["verdict"]
            if args.rt_reps > 1:
                print(f"realtime median run: {'PASS' if verdict else 'FAIL'}")
            out["realtime"] = runs
            out["timer-probe"] = probes
    if args.json is not None:
        args.json.write_text(json.dumps(out, indent=2, sort_keys=True))


if __name__ == "__main__":
    main()
