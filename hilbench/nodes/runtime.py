"""A node's life in any host: :func:`run_node` (a thread of ``hilbench run`` on ``virtual``, a
node process of ``hilbench run``, ``hilbench node``), and :func:`open_node`, the start-up a
node process does before it (docs/bench.md).

The launcher protocol on stdout/stdin of a node process: ``READY <role>`` once its bus is
open, the plant waits for ``GO`` on stdin, then prints ``PROGRESS <k> <n>`` every 10 periods;
the recorder logs until ``END`` on stdin (or stdin's end), which the launcher sends once every
other node process has exited.
The host-level knobs come from :func:`hilbench.settings.settings` (docs/settings.md).
"""

from __future__ import annotations

import cProfile
import gc
import json
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal

from hilbench.bus.factory import open_bus
from hilbench.core.build import build_codec
from hilbench.core.relay import relay_wanted
from hilbench.errors import ConfigError
from hilbench.nodes.affinity import pin_lockstep, pin_this_thread
from hilbench.nodes.base import Node
from hilbench.nodes.context import ROLES
from hilbench.nodes.gateway import GatewayNode
from hilbench.nodes.plant import PlantNode
from hilbench.nodes.recorder import Recorder
from hilbench.nodes.relay import build_relay, relayed
from hilbench.nodes.vcu import VcuNode
from hilbench.realtime.sched import set_timer_slack, take_fifo
from hilbench.scenario import Scenario
from hilbench.settings import settings

__all__ = ["RT_PRIORITIES", "make_node", "open_node", "run_node", "say", "tune_realtime"]

RT_PRIORITIES = {"gateway": 80, "plant": 70, "vcu": 60}
"""SCHED_FIFO priority of each clocked node in a realtime run (the recorder: SCHED_OTHER)."""


def say(*words: str) -> None:
    """One line of the launcher protocol on stdout."""
    sys.stdout.write(" ".join(words) + "\n")
    sys.stdout.flush()


def _wait_line(word: str, event: threading.Event, *, at_eof: bool = False) -> None:
    """Set ``event`` on the launcher's line ``word`` (or, ``at_eof``, when stdin closes)."""
    for line in sys.stdin:
        if line.strip() == word:
            event.set()
            return
    if at_eof:
        event.set()


def _progress(k: int, n: int, _state: object) -> None:
    if k % 10 == 0 or k == n:
        say("PROGRESS", str(k), str(n))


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
    conf = settings()
    if conf.rt == "off":
        return {"tuning": "off"}
    report: dict[str, Any] = {"tuning": "auto"}
    prio = RT_PRIORITIES.get(role)
    if prio is None:
        report["sched"] = "SCHED_OTHER"
    else:
        report["sched"], refused = take_fifo(prio)
        if refused is not None:
            report["sched_refused"] = refused
            sys.stderr.write(
                f"{role}: realtime: SCHED_FIFO {prio} refused ({refused}); SCHED_OTHER\n"
            )
    report["timer_slack_ns"] = 1 if set_timer_slack(1) else None
    gc.collect()
    gc.freeze()
    if prio is not None:
        gc.disable()
        node.gc_every_s = 1.0
        node.spin_s = max(0.0, conf.rt_spin_us) * 1e-6
    report["gc"] = "frozen, manual every 1 s" if prio is not None else "frozen"
    report["spin_us"] = node.spin_s * 1e6
    return report


def _profiled_run(node: Node, role: str, out_dir: Path) -> None:
    """``node.run()``; under cProfile into ``$HILBENCH_PROFILE/node-<role>.prof`` when that
    variable names a directory (``HILBENCH_PROFILE_CLOCK=cpu`` times with the calling thread's
    CPU clock instead of the wall clock: on ``virtual`` the nodes are threads of one process,
    and a process clock would charge each with the others' work).  cProfile follows the
    calling thread only."""
    conf = settings()
    if not conf.profile:
        node.run()
        return
    prof = cProfile.Profile(time.thread_time) if conf.profile_clock == "cpu" else cProfile.Profile()
    prof.enable()
    try:
        node.run()
    finally:
        prof.disable()
        target = Path(conf.profile)
        path = target if target.is_absolute() else out_dir / target
        path.mkdir(parents=True, exist_ok=True)
        prof.dump_stats(str(path / f"node-{role}.prof"))


def run_node(
    node: Node,
    role: str,
    out_dir: Path,
    *,
    cpu: int | None = None,
    host: Literal["process", "thread"] = "process",
) -> None:
    """Run ``node`` until the plant's STOP (or an error, which propagates) in its host.

    ``thread`` (the nodes of one ``hilbench run`` process): the thread is pinned to ``cpu``
    (a lockstep run's shared CPU, nodes.affinity) and the launcher collects the stats.
    ``process``: the process (already pinned to ``cpu``) is tuned for a realtime run
    (:func:`tune_realtime`), and ``node-<role>.json`` (:meth:`Node.report_stats`, the CPU,
    the tuning) is written to ``out_dir`` however the run ends.  Either host runs the node
    under cProfile when ``HILBENCH_PROFILE`` is set.
    """
    if host == "thread":
        pin_this_thread(cpu)  # the turns of a lockstep run on one CPU (nodes.affinity)
        _profiled_run(node, role, out_dir)
        return
    rt: dict[str, Any] | None = None
    watchdog = getattr(node, "watchdog", None)
    if watchdog is not None:  # a hang no signal ends (compiled code) ends this process
        watchdog.hard_exit = True
    try:
        if node.scn.clock.mode == "realtime":
            rt = tune_realtime(node, role)
        _profiled_run(node, role, out_dir)
    finally:
        stats = node.report_stats()
        if cpu is not None:
            stats["lockstep_cpu"] = cpu
        if rt is not None:
            stats["realtime"] = {
                **rt,
                "gc_max_ms": node.gc_max_s * 1e3,
                "first_misses": node.misses,
            }
        (out_dir / f"node-{role}.json").write_text(json.dumps(stats, sort_keys=True), "utf-8")


def make_node(
    role: str,
    scn: Scenario,
    bus: Any,
    *,
    out_dir: Path,
    base_dir: Path | None,
    channel_name: str,
    relay_host: Callable[[], Any] | None = None,
    **kw: Any,
) -> Node:
    """The node object of ``role`` on an open ``bus`` (codec on the scenario's DBC).

    A realtime run with ``bus.timing`` (nodes.relay): the VCU, gateway and plant send through
    the run's relay, which the recorder runs on a host bus of its own that ``relay_host``
    opens."""
    if role not in ROLES:
        raise ConfigError(f"role: expected one of {', '.join(ROLES)}, got {role!r}")
    kw.setdefault("codec", build_codec(scn, base_dir=base_dir))
    if relay_wanted(scn):  # realtime on the timed bus: the medium in the recorder's process
        if role != "recorder":
            bus = relayed(bus, role, kw["codec"], out_dir)
        elif relay_host is not None:
            kw["relay"] = build_relay(scn, kw["codec"], relay_host(), out_dir, base_dir)
    if role == "vcu":
        return VcuNode(scn, bus, out_dir=out_dir, **kw)
    if role == "gateway":
        return GatewayNode(scn, bus, base_dir=base_dir, **kw)
    if role == "plant":
        return PlantNode(scn, bus, base_dir=base_dir, network_log=out_dir / "network.log", **kw)
    return Recorder(scn, bus, path=out_dir / "bus.log", channel_name=channel_name, **kw)


def open_node(
    role: str,
    scn: Scenario,
    *,
    interface: str,
    channel: str,
    out_dir: Path,
    base_dir: Path,
    go_from_stdin: bool = True,
) -> tuple[Node, int | None]:
    """Start-up of a node process: pin it (lockstep), open its bus, build the node speaking
    the launcher protocol; (node, pinned CPU).  Without ``go_from_stdin`` the plant starts at
    once.  Raises HilbenchError (the bus closed again) for anything that fails."""
    cpu = pin_lockstep(role) if scn.clock.mode == "lockstep" else None
    bus = open_bus(interface, channel)
    go = threading.Event()
    extra: dict[str, Any] = {}
    if role == "plant":
        extra["go"] = go
        extra["progress"] = _progress
    if role == "recorder" and go_from_stdin:
        extra["until"] = go  # here: END from the launcher, once the other nodes have ended
    try:
        node = make_node(
            role,
            scn,
            bus,
            out_dir=out_dir,
            base_dir=base_dir,
            channel_name=channel,
            relay_host=lambda: open_bus(interface, channel),
            on_ready=lambda: say("READY", role),
            **extra,
        )
    except BaseException:
        bus.shutdown()
        raise
    if role == "plant":
        if go_from_stdin:
            threading.Thread(target=_wait_line, args=("GO", go), daemon=True).start()
        else:
            go.set()
    elif role == "recorder" and go_from_stdin:
        end = threading.Thread(target=_wait_line, args=("END", go), kwargs={"at_eof": True})
        end.daemon = True
        end.start()
    return node, cpu
