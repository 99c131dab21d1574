"""One bench node as its own process: ``python -m hilbench.nodes.process ROLE SCENARIO``.

The launcher protocol on stdout/stdin: the node prints ``READY <role>`` once its bus is open,
the plant waits for ``GO`` on stdin, then prints ``PROGRESS <k> <n>`` every 10 periods.  When
the node ends -- normally, by an error, or by SIGTERM -- it writes ``node-<role>.json`` (its
:func:`~hilbench.nodes.launcher.node_stats`) into the run directory; an error is one line on
stderr and exit 1.  This entry point imports only what a node needs (not the CLI), so the
four processes of a bench start quickly; ``hilbench node`` is the same for interactive use.
With ``HILBENCH_PROFILE=DIR`` in its environment the node runs under cProfile and writes
``DIR/node-<role>.prof`` (docs/bench.md, "Profiling").
"""

from __future__ import annotations

import argparse
import cProfile
import ctypes
import gc
import json
import os
import sys
import threading
import time
from pathlib import Path
from typing import Any

from hilbench.bus.factory import open_bus
from hilbench.errors import ConfigError, HilbenchError
from hilbench.nodes.affinity import pin_lockstep
from hilbench.nodes.base import Node
from hilbench.nodes.launcher import ROLES, make_node, node_stats
from hilbench.scenario import load_scenario

__all__ = ["PROFILE_ENV", "RT_ENV", "RT_PRIORITIES", "RT_SPIN_ENV", "main", "tune_realtime"]

RT_ENV = "HILBENCH_RT"
"""Environment variable: ``auto`` (default) tunes realtime node processes, ``off`` does not."""
RT_SPIN_ENV = "HILBENCH_RT_SPIN_US"
"""Environment variable: the hybrid wait's polling window before a deadline, us (1000)."""
RT_PRIORITIES = {"gateway": 80, "plant": 70, "vcu": 60}
"""SCHED_FIFO priority of each clocked node in a realtime run (the recorder: SCHED_OTHER)."""
_PR_SET_TIMERSLACK = 29

PROFILE_ENV = "HILBENCH_PROFILE"
"""Environment variable: a directory (relative: in the run directory) for per-node profiles."""


def _say(*words: str) -> None:
    sys.stdout.write(" ".join(words) + "\n")
    sys.stdout.flush()


def _wait_go(go: threading.Event) -> None:
    for line in sys.stdin:
        if line.strip() == "GO":
            go.set()
            return


def _progress(k: int, n: int, _state: object) -> None:
    if k % 10 == 0 or k == n:
        _say("PROGRESS", str(k), str(n))


def _set_timer_slack(ns: int) -> bool:
    """prctl(PR_SET_TIMERSLACK, ns) for this thread (Linux); False where unavailable."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return int(libc.prctl(_PR_SET_TIMERSLACK, ctypes.c_ulong(ns), 0, 0, 0)) == 0
    except (OSError, AttributeError):
        return False


def tune_realtime(node: Node, role: str) -> dict[str, Any]:
    """Prepare this node process for a realtime run; returns what was done (node-ROLE.json).

    Unless ``HILBENCH_RT=off``: SCHED_FIFO at :data:`RT_PRIORITIES` (gateway 80 > plant 70 >
    VCU 60; the recorder stays SCHED_OTHER) where the kernel permits it, else the reason is
    recorded and the node runs SCHED_OTHER; timer slack 1 ns; ``gc.freeze()`` (start-up
    objects leave the collector's view) and, for the three clocked nodes, automatic
    collection off with a full collection every second at a quiet moment
    (:meth:`Node.wait_until`); a hybrid wait that polls the last ``HILBENCH_RT_SPIN_US``
    (default 1000) us before each deadline.  CPU affinity is left to the kernel (docs/bench.md).
    """
    if os.environ.get(RT_ENV, "auto") == "off":
        return {"tuning": "off"}
    raw = os.environ.get(RT_SPIN_ENV, "1000")
    try:
        spin_us = float(raw)
    except ValueError:
        raise ConfigError(f"{RT_SPIN_ENV}: expected microseconds, got {raw!r}") from None
    report: dict[str, Any] = {"tuning": "auto"}
    prio = RT_PRIORITIES.get(role)
    if prio is None:
        report["sched"] = "SCHED_OTHER"
    else:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(prio))
            report["sched"] = f"SCHED_FIFO {prio}"
        except (OSError, AttributeError) as exc:
            report["sched"] = "SCHED_OTHER"
            report["sched_refused"] = str(exc)
            sys.stderr.write(f"{role}: realtime: SCHED_FIFO {prio} refused ({exc}); SCHED_OTHER\n")
    report["timer_slack_ns"] = 1 if _set_timer_slack(1) else None
    gc.collect()
    gc.freeze()
    if prio is not None:
        gc.disable()
        node.gc_every_s = 1.0
        node.spin_s = max(0.0, spin_us) * 1e-6
    report["gc"] = "frozen, manual every 1 s" if prio is not None else "frozen"
    report["spin_us"] = node.spin_s * 1e6
    return report


def _run(node: Node, role: str, out: Path) -> None:
    """``node.run()``; under cProfile into ``$HILBENCH_PROFILE/node-<role>.prof`` when that
    variable names a directory (``HILBENCH_PROFILE_CLOCK=cpu`` times with the process CPU
    clock instead of the wall clock)."""
    target = os.environ.get(PROFILE_ENV)
    if not target:
        node.run()
        return
    timer = time.process_time if os.environ.get(PROFILE_ENV + "_CLOCK") == "cpu" else None
    prof = cProfile.Profile(timer) if timer is not None else cProfile.Profile()
    prof.enable()
    try:
        node.run()
    finally:
        prof.disable()
        path = Path(target) if Path(target).is_absolute() else out / target
        path.mkdir(parents=True, exist_ok=True)
        prof.dump_stats(str(path / f"node-{role}.prof"))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m hilbench.nodes.process")
    ap.add_argument("role", choices=ROLES)
    ap.add_argument("scenario", type=Path)
    ap.add_argument("--interface", required=True)
    ap.add_argument("--channel", required=True)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--base-dir", type=Path, default=None)
    args = ap.parse_args(argv)
    role: str = args.role
    cpu: int | None = None
    try:
        scn = load_scenario(args.scenario, files_dir=args.base_dir)
        if scn.clock.mode == "lockstep":
            cpu = pin_lockstep(role)
        bus = open_bus(args.interface, args.channel)
    except HilbenchError as exc:
        sys.stderr.write(f"{role}: {exc}\n")
        return 1
    go = threading.Event()
    extra: dict[str, Any] = {}
    if role == "plant":
        extra["go"] = go
        extra["progress"] = _progress
        threading.Thread(target=_wait_go, args=(go,), daemon=True).start()
    node = None
    rt: dict[str, Any] | None = None
    try:
        node = make_node(
            role,
            scn,
            bus,
            out_dir=args.out,
            base_dir=args.base_dir or args.scenario.parent,
            channel_name=args.channel,
            on_ready=lambda: _say("READY", role),
            **extra,
        )
        if scn.clock.mode == "realtime":
            rt = tune_realtime(node, role)
        _run(node, role, args.out)
    except HilbenchError as exc:
        sys.stderr.write(f"{role}: {exc}\n")
        return 1
    finally:
        if node is not None:
            stats = node_stats(node)
            if cpu is not None:
                stats["lockstep_cpu"] = cpu
            if rt is not None:
                stats["realtime"] = {
                    **rt,
                    "gc_max_ms": node.gc_max_s * 1e3,
                    "first_misses": node.misses,
                }
            (args.out / f"node-{role}.json").write_text(
                json.dumps(stats, sort_keys=True), encoding="utf-8"
            )
            node.close()
        else:
            bus.shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
