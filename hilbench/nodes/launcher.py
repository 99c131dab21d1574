"""``hilbench run``: start the three nodes and the recorder, run, stop, write the run directory.

On ``virtual`` the nodes are threads of this process (python-can's virtual bus is in-process);
on ``socketcan`` and ``udp-netns`` each node is its own process (``python -m
hilbench.nodes.process ROLE``), inside a private network namespace for ``udp-netns``; either
way a node runs through :func:`~hilbench.nodes.runtime.run_node`.  Start-up is out of band
(each node prints ``READY`` once its bus is open; the plant starts on ``GO``), so the log
holds only the run.

Everything a run needs is checked before the run directory is made (interface, DBC, delay
trace, controller): bad input leaves nothing behind.  Failures during a run (docs/faults.md):

* a node process that dies (exit code, signal) or stops (SIGSTOP: state ``T`` for
  ``hang_s``) is named; a node thread that raises is named;
* Ctrl-C (KeyboardInterrupt in the launcher) stops the run;
* either way the rest is shut down in order -- VCU and gateway, then the plant, then the
  recorder, which drains the bus last -- each waited for while it makes progress (SIGTERM;
  SIGKILL for one idle for ``bus.stop_grace_s``: nodes.stopping), the log is
  decoded as far as it goes and metrics.json says ``"complete": false``; then the error (or
  the KeyboardInterrupt) is raised.
"""

from __future__ import annotations

import contextlib
import copy
import itertools
import os
import tempfile
import threading
import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import ExitStack
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import can
from can.bus import CanProtocol

from hilbench.bus.bridge import BusBridge, is_python_can_interface, open_python_can
from hilbench.bus.codec import Codec
from hilbench.bus.factory import INTERFACES, detect_default_interface, open_bus
from hilbench.bus.netns import netns_available
from hilbench.core.build import build_bench, build_codec
from hilbench.errors import BusError, ConfigError, NodeError, ScenarioError
from hilbench.nodes.affinity import lockstep_cpu
from hilbench.nodes.base import Node
from hilbench.nodes.context import (
    ROLES,
    STOP_ORDER,
    BenchContext,
    Outcome,
    Progress,
    Sidecar,
    bench_roles,
)
from hilbench.nodes.finalize import finalize_run
from hilbench.nodes.procs import describe_exit, process_state, run_processes
from hilbench.nodes.readiness import READY_TIMEOUT_S, Liveness, ReadyWatch, thread_probe
from hilbench.nodes.recorder import Recorder
from hilbench.nodes.rendezvous import rendezvous, write_rendezvous
from hilbench.nodes.runtime import make_node, run_node
from hilbench.nodes.stopping import BenchStall, Member, stop_members
from hilbench.realtime.probe import StallProbe
from hilbench.scenario import Scenario, dump_scenario
from hilbench.settings import write_settings

__all__ = [
    "ROLES",
    "BenchContext",
    "BenchResult",
    "Sidecar",
    "describe_exit",
    "process_state",
    "refuse_bus_timing",
    "resolve_interface",
    "run_bench",
]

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


def refuse_bus_timing(scn: Scenario, scenario_file: str | None = None) -> None:
    """What the bench's nodes do not model of the network's own timing (docs/network.md) is
    refused in one line (a ScenarioError naming ``scenario_file``, else the scenario's name)
    rather than run silently without it: ``bus.timing`` beside an external node in realtime
    (its frames do not pass the relay), and in lockstep beside the gateway's outage windows
    (``faults.outages``)."""
    if scn.bus.timing is None:
        return
    where = scenario_file or f"scenario {scn.name}"
    if scn.clock.mode != "lockstep":
        if scn.bus.external:
            raise ScenarioError(
                where,
                "bus.timing",
                "expected null beside bus.external in a realtime run: an external node's "
                "frames reach the host bus directly, not through the bench's timed bus",
            )
        return  # the relay (nodes.relay) carries the realtime bench's frames, faults too
    if scn.faults.outages:
        raise ScenarioError(
            where,
            "bus.timing",
            "expected null beside faults.outages in a lockstep hilbench run: an outage is "
            "judged at the release time, which on the timed bus only the plant's medium "
            "knows, not the gateway node that announces it (use hilbench sim, which models "
            "both)",
        )


def preflight(
    scn: Scenario,
    iface: str,
    channel: str,
    base_dir: Path | None,
    bus_kwargs: Mapping[str, Any] | None = None,
) -> Codec:
    """Check everything a run needs before anything is written; the run's codec."""
    refuse_bus_timing(scn)
    hardware = is_python_can_interface(iface)
    if iface not in INTERFACES and not hardware:
        open_python_can(iface, channel, {})  # raises the one line naming what is expected
    if hardware and scn.bus.timing is not None:
        raise ConfigError(
            f"bus.timing: interface {iface} is a real bus with timing of its own; "
            "expected null (bus.timing models the bus on virtual, socketcan and udp-netns)"
        )
    if hardware and scn.clock.mode == "lockstep":
        raise ConfigError(
            f"clock.mode lockstep: interface {iface} is a real bus, and a real ECU cannot "
            "follow lockstep ticks; run it in realtime (--set clock.mode=realtime)"
        )
    if bus_kwargs and not hardware:
        raise ConfigError(
            f"--bus-kwargs: only for a python-can hardware interface (pcan, kvaser, ...), "
            f"not {iface}"
        )
    codec = build_codec(scn, base_dir=base_dir)
    build_bench(scn, base_dir=base_dir, codec=codec).sbw.plant.close()  # checked, not kept
    if hardware:
        open_python_can(iface, channel, dict(bus_kwargs or {})).shutdown()
    elif iface == "socketcan":
        open_bus("socketcan", channel).shutdown()
    elif iface == "udp-netns":
        ok, why = netns_available()
        if not ok:
            raise BusError(f"interface udp-netns unavailable: {why}")
    return codec


def run_bench(
    scn: Scenario,
    *,
    out_dir: Path,
    base_dir: Path | None = None,
    interface: str = "auto",
    channel: str = "vcan0",
    progress: Progress | None = None,
    announce: Callable[[str], None] | None = None,
    ready_timeout_s: float = READY_TIMEOUT_S,
    include_timing: bool = True,
    sidecar: Sidecar | None = None,
    hang_s: float = 1.0,
    set_by: Mapping[str, object] | None = None,
    ready_stall_s: float | None = None,
    bus_kwargs: Mapping[str, Any] | None = None,
) -> BenchResult:
    """Run ``scn`` over a CAN bus and write ``out_dir`` (bus.log, trace.csv, metrics.json, ...).

    The nodes get up to ``ready_timeout_s`` to say READY while they make progress, and a node
    whose CPU time stands still for ``ready_stall_s`` (default: the scenario's
    ``bus.stall_s``) fails the start (nodes/readiness.py).

    ``sidecar`` (tests, tools) is entered once every node is up and before the run starts,
    and left when it ends.  ``scn.bus.external`` names nodes the bench does not start
    (docs/can.md, "External VCU"); on ``virtual`` the bench's channel is then bridged to
    python-can's own ``virtual`` channel ``channel``, which another thread of this process
    (a test, a notebook) joins with plain python-can.  A python-can hardware interface
    (``pcan``, ...; ``bus_kwargs`` go to ``can.Bus``) runs the nodes as threads bridged to
    that one bus (hilbench.bus.bridge).  Raises ConfigError/BusError before writing anything for bad
    input, NodeError (after writing partial metrics) when a node fails, KeyboardInterrupt
    (likewise) on Ctrl-C.
    """
    t_start = time.monotonic()
    if ready_stall_s is None:
        ready_stall_s = scn.bus.stall_s
    iface = resolve_interface(interface, channel, announce)
    codec = preflight(scn, iface, channel, base_dir, bus_kwargs)
    roles = bench_roles(scn.bus.external)
    calibration: dict[str, object] | None = None
    if scn.clock.mode == "realtime" and scn.clock.dilation == "auto":
        scn, calibration = _resolve_auto_dilation(scn, base_dir, announce)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "scenario.yaml").write_text(dump_scenario(scn, overrides=set_by), encoding="utf-8")
    write_settings(out_dir)  # the HILBENCH_* values the run saw (docs/settings.md)
    outcome = Outcome()
    probe = _probe_for(scn, out_dir)
    sidecar = _with_probe(probe, sidecar)
    bridge: BusBridge | None = None
    if iface == "virtual" or is_python_can_interface(iface):
        chan = f"hilbench-{os.getpid()}-{next(_RUN_IDS)}"
        # the channel another party joins: the hardware's, or python-can's virtual channel
        _rendezvous(scn, out_dir, iface, channel, base_dir, None, ())
        watch = ReadyWatch(
            dict.fromkeys(roles, time.process_time),
            timeout_s=ready_timeout_s,
            stall_s=ready_stall_s,
        )
        outer: can.BusABC | None = None
        if iface != "virtual":
            outer = open_python_can(iface, channel, dict(bus_kwargs or {}))
        elif scn.bus.external:
            outer = can.Bus(interface="virtual", channel=channel, protocol=CanProtocol.CAN_FD)
        bridge = BusBridge(outer, chan) if outer is not None else None
        try:
            stats = _run_threads(
                scn, out_dir, base_dir, chan, progress, watch, sidecar, outcome, roles
            )
        finally:
            if bridge is not None:
                bridge.close()
        chan = channel if bridge is not None else chan
    else:
        chan = channel
        stats = run_processes(
            out_dir,
            base_dir,
            iface,
            channel,
            progress,
            ready_timeout_s,
            sidecar,
            hang_s,
            outcome,
            ready_stall_s,
            roles,
            announce,
            stall_s=scn.bus.stall_s,
            grace_s=scn.bus.stop_grace_s,
            rendezvous=partial(_rendezvous, scn, out_dir, iface, channel, base_dir),
        )
    failure = "interrupted (Ctrl-C)" if outcome.interrupted else outcome.failure
    if outcome.started or (out_dir / "bus.log").exists():
        metrics = finalize_run(
            out_dir,
            scn,
            node_stats=stats,
            interface=iface,
            include_timing=include_timing,
            codec=codec,
            failure=failure,
            probe=None if probe is None else probe.report,
            calibration=calibration,
            bridge=None if bridge is None else bridge.report(),
        )
    else:
        metrics = {}
    if outcome.interrupted:
        raise KeyboardInterrupt
    if outcome.failure is not None:
        raise NodeError(outcome.failure)
    return BenchResult(
        metrics=metrics,
        out_dir=out_dir,
        interface=iface,
        channel=chan,
        node_stats=stats,
        wall_s=time.monotonic() - t_start,
    )


def _rendezvous(
    scn: Scenario,
    out_dir: Path,
    iface: str,
    channel: str,
    base_dir: Path | None,
    netns: str | None,
    prefix: tuple[str, ...],
) -> None:
    """Write rendezvous.json (nodes.rendezvous) before any node starts."""
    content = rendezvous(
        scn, interface=iface, channel=channel, base_dir=base_dir, netns=netns, exec_prefix=prefix
    )
    write_rendezvous(out_dir, content)


# -- realtime: the stall probe and the automatic dilation ----------------------------------
def _resolve_auto_dilation(
    scn: Scenario, base_dir: Path | None, announce: Callable[[str], None] | None
) -> tuple[Scenario, dict[str, object]]:
    """``clock.dilation: auto`` -> the calibrated number (hilbench.realtime.dilation)."""
    from hilbench.realtime.dilation import calibrate

    with tempfile.TemporaryDirectory(prefix="hilbench-calibrate-") as tmp:
        cal = calibrate(scn, base_dir=base_dir, probe_dir=Path(tmp))
    if announce is not None:
        announce(cal.describe(scn.ts_s))
    clock = scn.clock.model_copy(update={"dilation": cal.dilation})
    return scn.model_copy(update={"clock": clock}), cal.as_dict()


def _probe_for(scn: Scenario, out_dir: Path) -> StallProbe | None:
    """The stall probe of a realtime run (``clock.probe``): it wakes every ms of wall time
    per unit of dilation (at most 5 ms) and calls a wake-up half a period late a gap."""
    if scn.clock.mode != "realtime" or not scn.clock.probe:
        return None
    period = 0.001 * min(scn.clock.factor, 5.0)
    return StallProbe(out_dir, period_s=period, threshold_s=period / 2)


def _with_probe(probe: StallProbe | None, sidecar: Sidecar | None) -> Sidecar | None:
    """``sidecar`` with the probe running around it (the probe starts first, ends last)."""
    if probe is None:
        return sidecar

    @contextlib.contextmanager
    def both(ctx: BenchContext) -> Iterator[None]:
        with probe.running(), sidecar(ctx) if sidecar is not None else contextlib.nullcontext():
            yield

    return both


# -- threads (virtual) ---------------------------------------------------------------------
def _run_threads(
    scn: Scenario,
    out_dir: Path,
    base_dir: Path | None,
    chan: str,
    progress: Progress | None,
    watch: ReadyWatch,
    sidecar: Sidecar | None,
    outcome: Outcome,
    roles: tuple[str, ...] = ROLES,
) -> dict[str, dict[str, Any]]:
    go = threading.Event()
    stops = {r: threading.Event() for r in roles}
    ready = {r: threading.Event() for r in roles}
    nodes: dict[str, Node] = {}
    errors: dict[str, BaseException] = {}
    failed = threading.Event()
    with ExitStack() as stack:
        for role in roles:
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
                relay_host=lambda: open_bus("virtual", chan),
                stop=stops[role],
                on_ready=ready[role].set,
                **extra,
            )

        cpu = lockstep_cpu() if scn.clock.mode == "lockstep" else None

        def target(role: str) -> None:
            try:
                run_node(nodes[role], role, out_dir, cpu=cpu, host="thread")
            except Exception as exc:
                errors.setdefault(role, exc)
                failed.set()

        recorder = nodes["recorder"]
        assert isinstance(recorder, Recorder)
        threads = {
            r: threading.Thread(target=target, args=(r,), name=f"hilbench-{r}", daemon=True)
            for r in roles
            if r != "recorder"  # a tap of the in-process bus (Recorder.start_tap)
        }
        recorder.start_tap()
        stack.callback(recorder.finish_tap)
        for t in threads.values():
            t.start()
        try:
            while pending := [r for r in roles if not ready[r].is_set()]:
                if failed.is_set():  # a node raised while starting: reported below
                    break
                given_up = watch.stalled(pending)
                if given_up is not None:
                    outcome.fail(
                        f"{given_up[0]} did not come up on virtual bus {chan}: {given_up[1]}"
                    )
                    break
                ready[pending[0]].wait(min(0.1, watch.left_s()))
            else:
                with ExitStack() as side:
                    if sidecar is not None:
                        side.enter_context(sidecar(BenchContext("virtual", chan, (), out_dir)))
                    outcome.started = True
                    go.set()
                    lives = {r: Liveness(thread_probe(t.native_id)) for r, t in threads.items()}
                    stall = BenchStall(lives, lambda: recorder.frames, scn.bus.stall_s)
                    while threads["plant"].is_alive() and not failed.is_set():
                        threads["plant"].join(0.1)
                        if (hung := getattr(nodes.get("vcu"), "hung", None)) is not None:
                            outcome.fail(f"vcu failed: {hung}")  # its thread may be asleep
                            break
                        if (why := stall.check()) is not None:
                            outcome.fail(why)
                            break
        except KeyboardInterrupt:
            outcome.interrupted = True
        if errors:
            role, exc = next(iter(errors.items()))
            outcome.fail(f"{role} failed: {exc}")
        left = _stop_threads(threads, stops, outcome, scn)
        for role, exc in errors.items():
            outcome.fail(f"{role} failed: {exc}")
        recorder.end_relay_tap()  # a realtime timed bus: its last frames, before the counts
        if recorder.tap_error is not None:
            outcome.fail(f"recorder failed: {recorder.tap_error}")
        # a snapshot: a node thread that could not be stopped must not move the counts
        # after they were taken (it sends no more into the log once the tap is gone)
        stats = {r: copy.deepcopy(n.report_stats()) for r, n in nodes.items()}
        for role in left:
            stats[role]["not_stopped"] = True
    return stats


def _stop_threads(
    threads: dict[str, threading.Thread],
    stops: dict[str, threading.Event],
    outcome: Outcome,
    scn: Scenario,
) -> list[str]:
    """Stop the node threads group by group (:data:`STOP_ORDER`); the roles left running.

    After a normal run every node ends by itself at the plant's STOP (one idle for
    ``bus.stall_s`` is then told to stop, a failure); after a failure or an interrupt each
    group is told to stop.  Either way a thread is waited for while it makes progress
    (nodes.stopping): the recorder's tap stays on until every node thread has ended.
    """
    abort = outcome.failure is not None or outcome.interrupted
    left: list[str] = []
    b = scn.bus
    for roles in STOP_ORDER:
        group = {
            r: Member(
                alive=threads[r].is_alive,
                request=stops[r].set,
                live=Liveness(thread_probe(threads[r].native_id)),
            )
            for r in roles
            if r in threads  # a tap recorder has no thread
        }
        if not abort:
            late = stop_members(group, grace_s=b.stall_s, max_s=b.stall_s, ask=False)
            for role in [r for r, m in group.items() if m.alive() or r in late]:
                outcome.fail(f"{role} did not stop after the plant's STOP")
        given_up = stop_members(group, grace_s=b.stop_grace_s, max_s=b.stall_s)
        for role, why in given_up.items():
            outcome.fail(f"{role} did not stop: {why}")
            left.append(role)
    return left
