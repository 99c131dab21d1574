"""``hilbench run``: start the three nodes and the recorder, run, stop, write the run directory.

On ``virtual`` the nodes are threads of this process (python-can's virtual bus is in-process);
on ``socketcan`` and ``udp-netns`` each node is its own process (``hilbench node ROLE``), inside
a private network namespace for ``udp-netns``.  Start-up is out of band (each node prints
``READY`` once its bus is open; the plant starts on ``GO``), so the log holds only the run.
"""

from __future__ import annotations

import itertools
import json
import os
import selectors
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from hilbench.bus.factory import detect_default_interface, open_bus
from hilbench.bus.netns import netns_exec_prefix, private_netns
from hilbench.errors import ConfigError, NodeError
from hilbench.nodes.base import Node
from hilbench.nodes.finalize import finalize_run
from hilbench.nodes.gateway import GatewayNode
from hilbench.nodes.plant import PlantNode
from hilbench.nodes.recorder import Recorder
from hilbench.nodes.vcu import VcuNode
from hilbench.scenario import Scenario, dump_scenario

__all__ = ["ROLES", "BenchResult", "make_node", "resolve_interface", "run_bench"]

ROLES = ("recorder", "vcu", "gateway", "plant")
Progress = Callable[[int, int], None]
_RUN_IDS = itertools.count()


@dataclass
class BenchResult:
    metrics: dict[str, object]
    out_dir: Path
    interface: str
    channel: str
    node_stats: dict[str, dict[str, Any]] = field(default_factory=dict)
    wall_s: float = 0.0
    """Wall time of the whole run (start-up, run, decoding the log), s."""


def resolve_interface(
    interface: str, channel: str, announce: Callable[[str], None] | None = None
) -> str:
    """``auto`` -> socketcan on ``channel`` if it exists, else virtual (announced in one line)."""
    if interface != "auto":
        return interface
    det = detect_default_interface(channel)
    if announce is not None:
        announce(det.reason)
    return det.interface


def make_node(
    role: str,
    scn: Scenario,
    bus: Any,
    *,
    out_dir: Path,
    base_dir: Path | None,
    channel_name: str,
    **kw: Any,
) -> Node:
    """The node object of ``role`` on an open ``bus``."""
    if role == "vcu":
        return VcuNode(scn, bus, out_dir=out_dir, **kw)
    if role == "gateway":
        return GatewayNode(scn, bus, base_dir=base_dir, **kw)
    if role == "plant":
        return PlantNode(scn, bus, **kw)
    if role == "recorder":
        return Recorder(scn, bus, path=out_dir / "bus.log", channel_name=channel_name, **kw)
    raise ConfigError(f"role: expected one of {', '.join(ROLES)}, got {role!r}")


def node_stats(node: Node) -> dict[str, Any]:
    s = node.stats
    out: dict[str, Any] = {
        "sent": s.sent,
        "received": s.received,
        "foreign": s.foreign,
        "deadline_misses": s.deadline_misses,
        "sent_by_name": s.by_name,
    }
    if isinstance(node, GatewayNode) and node.release_error.count:
        out["release_error_ms"] = {
            "p50": 1e3 * (node.release_error.quantile(0.5) or 0.0),
            "p99": 1e3 * (node.release_error.quantile(0.99) or 0.0),
            "max": 1e3 * (node.release_error.max or 0.0),
        }
    if isinstance(node, PlantNode):
        out["periods"] = node.periods
        out["run_wall_s"] = node.run_wall_s
    return out


def run_bench(
    scn: Scenario,
    *,
    out_dir: Path,
    base_dir: Path | None = None,
    interface: str = "auto",
    channel: str = "vcan0",
    progress: Progress | None = None,
    announce: Callable[[str], None] | None = None,
    ready_timeout_s: float = 30.0,
    include_timing: bool = True,
) -> BenchResult:
    """Run ``scn`` over a CAN bus and write ``out_dir`` (bus.log, trace.csv, metrics.json, ...)."""
    t_start = time.monotonic()
    iface = resolve_interface(interface, channel, announce)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "scenario.yaml").write_text(dump_scenario(scn), encoding="utf-8")
    if iface == "virtual":
        chan = f"hilbench-{os.getpid()}-{next(_RUN_IDS)}"
        stats = _run_threads(scn, out_dir, base_dir, chan, progress, ready_timeout_s)
    elif iface in ("socketcan", "udp-netns"):
        chan = channel
        stats = _run_processes(scn, out_dir, base_dir, iface, channel, progress, ready_timeout_s)
    else:
        raise ConfigError(
            f"bus.interface: expected auto, virtual, socketcan or udp-netns, got {iface!r}"
        )
    metrics = finalize_run(
        out_dir, scn, node_stats=stats, interface=iface, include_timing=include_timing
    )
    return BenchResult(
        metrics=metrics,
        out_dir=out_dir,
        interface=iface,
        channel=chan,
        node_stats=stats,
        wall_s=time.monotonic() - t_start,
    )


# -- threads (virtual) ---------------------------------------------------------------------
def _run_threads(
    scn: Scenario,
    out_dir: Path,
    base_dir: Path | None,
    chan: str,
    progress: Progress | None,
    ready_timeout_s: float,
) -> dict[str, dict[str, Any]]:
    stop, go = threading.Event(), threading.Event()
    ready = {r: threading.Event() for r in ROLES}
    nodes: dict[str, Node] = {}
    errors: dict[str, BaseException] = {}
    with ExitStack() as stack:
        for role in ROLES:
            bus = open_bus("virtual", chan)
            stack.callback(bus.shutdown)
            extra: dict[str, Any] = {}
            if role == "plant":
                extra["go"] = go
                if progress is not None:
                    extra["progress"] = lambda k, n, _st: progress(k, n)
            nodes[role] = make_node(
                role,
                scn,
                bus,
                out_dir=out_dir,
                base_dir=base_dir,
                channel_name="vcan0",
                stop=stop,
                on_ready=ready[role].set,
                **extra,
            )

        def target(role: str) -> None:
            try:
                nodes[role].run()
            except BaseException as exc:
                errors[role] = exc
                stop.set()

        threads = {
            r: threading.Thread(target=target, args=(r,), name=f"hilbench-{r}", daemon=True)
            for r in ROLES
        }
        for t in threads.values():
            t.start()
        deadline = time.monotonic() + ready_timeout_s
        for role in ROLES:
            if not ready[role].wait(max(0.0, deadline - time.monotonic())):
                stop.set()
                raise NodeError(
                    f"{role} did not come up on virtual bus {chan} within {ready_timeout_s:g} s"
                )
        go.set()
        threads["plant"].join()
        for role in ROLES:
            threads[role].join(timeout=10.0)
            if threads[role].is_alive():
                stop.set()
                threads[role].join(timeout=5.0)
        if errors:
            role, exc = next(iter(errors.items()))
            raise NodeError(f"{role} failed: {exc}") from exc
    return {r: node_stats(n) for r, n in nodes.items()}


# -- processes (socketcan, udp-netns) ------------------------------------------------------
@contextmanager
def _prefix(iface: str) -> Iterator[list[str]]:
    if iface == "udp-netns":
        with private_netns() as ns:
            yield netns_exec_prefix(ns)
    else:
        yield []


def _run_processes(
    scn: Scenario,
    out_dir: Path,
    base_dir: Path | None,
    iface: str,
    channel: str,
    progress: Progress | None,
    ready_timeout_s: float,
) -> dict[str, dict[str, Any]]:
    scenario_file = out_dir / "scenario.yaml"
    procs: dict[str, subprocess.Popen[str]] = {}
    logs: dict[str, IO[str]] = {}
    with _prefix(iface) as prefix, ExitStack() as stack:
        for role in ROLES:
            cmd = [
                *prefix,
                sys.executable,
                "-m",
                "hilbench",
                "node",
                role,
                str(scenario_file),
                "--interface",
                iface,
                "--channel",
                channel,
                "--out",
                str(out_dir),
                "--launched",
            ]
            if base_dir is not None:
                cmd += ["--base-dir", str(base_dir)]
            logs[role] = stack.enter_context((out_dir / f"node-{role}.stderr").open("w"))
            procs[role] = subprocess.Popen(
                cmd,
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=logs[role],
                text=True,
                bufsize=1,
            )
            stack.callback(_reap, procs[role])
        sel = selectors.DefaultSelector()
        for role, p in procs.items():
            assert p.stdout is not None
            sel.register(p.stdout, selectors.EVENT_READ, role)
        pending = set(ROLES)
        deadline = time.monotonic() + ready_timeout_s
        while pending:
            left = deadline - time.monotonic()
            dead = [r for r in pending if procs[r].poll() is not None]
            if dead or left <= 0:
                who = dead[0] if dead else sorted(pending)[0]
                raise NodeError(
                    f"{who} did not come up on {iface} {channel} "
                    f"within {ready_timeout_s:g} s{_tail(out_dir, who)}"
                )
            for key, _ in sel.select(min(left, 0.2)):
                line = key.fileobj.readline()  # type: ignore[union-attr]
                if line.startswith("READY"):
                    pending.discard(key.data)
        plant = procs["plant"]
        assert plant.stdin is not None
        plant.stdin.write("GO\n")
        plant.stdin.flush()
        _monitor(procs, sel, out_dir, progress)
    stats: dict[str, dict[str, Any]] = {}
    for role in ROLES:
        f = out_dir / f"node-{role}.json"
        if f.exists():
            stats[role] = json.loads(f.read_text(encoding="utf-8"))
    return stats


def _monitor(
    procs: dict[str, subprocess.Popen[str]],
    sel: selectors.BaseSelector,
    out_dir: Path,
    progress: Progress | None,
) -> None:
    """Follow the run; a node that dies stops the others within about a second."""
    while True:
        for key, _ in sel.select(0.2):
            line = key.fileobj.readline()  # type: ignore[union-attr]
            if line.startswith("PROGRESS") and progress is not None:
                _, k, n = line.split()
                progress(int(k), int(n))
        codes = {r: p.poll() for r, p in procs.items()}
        failed = [r for r, c in codes.items() if c not in (None, 0)]
        if failed:
            for p in procs.values():
                if p.poll() is None:
                    p.terminate()
            role = failed[0]
            raise NodeError(f"{role} died (exit {codes[role]}){_tail(out_dir, role)}")
        if codes["plant"] == 0:
            end = time.monotonic() + 10.0
            while time.monotonic() < end and any(p.poll() is None for p in procs.values()):
                time.sleep(0.05)
            late = [r for r, p in procs.items() if p.poll() is None]
            if late:
                raise NodeError(f"{', '.join(late)} did not stop after the plant's STOP")
            bad = [r for r, p in procs.items() if p.returncode != 0]
            if bad:
                raise NodeError(
                    f"{bad[0]} failed (exit {procs[bad[0]].returncode}){_tail(out_dir, bad[0])}"
                )
            return


def _reap(p: subprocess.Popen[str]) -> None:
    if p.poll() is None:
        p.terminate()
        try:
            p.wait(2.0)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def _tail(out_dir: Path, role: str) -> str:
    f = out_dir / f"node-{role}.stderr"
    try:
        lines = [ln for ln in f.read_text(encoding="utf-8").splitlines() if ln.strip()]
    except OSError:
        return ""
    return f": {lines[-1]}" if lines else ""
