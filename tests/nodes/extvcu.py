"""Shared by the external-VCU tests (host tier here, vcan tier in tests/vcan): the scenario,
the in-process plugin run of the example's controller, the example as a thread or a process,
and what must be equal between them."""

from __future__ import annotations

import contextlib
import json
import subprocess
import sys
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from hilbench.nodes import BenchContext, BenchResult, Sidecar, run_bench
from hilbench.scenario import Scenario, load_scenario
from tests.helpers import ROOT

SCENARIO = ROOT / "scenarios" / "motorway-exit.yaml"
PATH_CSV = ROOT / "scenarios" / "paths" / "motorway-exit.csv"
EXAMPLE = ROOT / "examples" / "external_vcu.py"
if str(EXAMPLE.parent) not in sys.path:
    sys.path.insert(0, str(EXAMPLE.parent))  # the in-process plugin: external_vcu:plugin

#: metrics.json keys that differ by construction between the in-process VCU and the external
#: one: who computed (label, guard, solver calls from vcu.csv, the VCU's own fallback and
#: hold counts), the bus account (the external VCU announces itself with HB_VCU frames
#: before START) and the external block itself.
DIFFER = {"bus", "controller", "controller_guard", "external_vcu", "solver_calls", "faults"}


def scenario(
    mode: str = "lockstep", duration_s: float | None = None, extra: dict[str, object] | None = None
) -> Scenario:
    ov: dict[str, object] = {"duration_s": duration_s, "clock.mode": mode, **(extra or {})}
    return load_scenario(SCENARIO, overrides=ov)


def plugin_run(out: Path, duration_s: float | None = None) -> BenchResult:
    """The example's controller inside the bench's own VCU node (controller.kind plugin)."""
    plugin: dict[str, object] = {
        "controller.kind": "plugin",
        "controller.plugin": "external_vcu:plugin",
    }
    scn = scenario(duration_s=duration_s, extra=plugin)
    return run_bench(
        scn, out_dir=out, base_dir=SCENARIO.parent, interface="virtual", include_timing=False
    )


def example_args(interface: str, channel: str, *extra: str) -> list[str]:
    return ["-i", interface, "-c", channel, "--path", str(PATH_CSV), "--timeout", "30", *extra]


def thread_sidecar(args: list[str], result: dict[str, Any]) -> Sidecar:
    """The example's ``main(args)`` in a thread of this process (python-can ``virtual``)."""
    import external_vcu  # type: ignore[import-not-found]  # examples/, not a package

    @contextlib.contextmanager
    def side(_ctx: BenchContext) -> Iterator[None]:
        th = threading.Thread(
            target=lambda: result.update(code=external_vcu.main(args)), daemon=True
        )
        th.start()
        try:
            yield
        finally:
            th.join(30.0)

    return side


def process_sidecar(args: Callable[[BenchContext], list[str]], result: dict[str, Any]) -> Sidecar:
    """The example as its own process (inside the bench's network namespace on udp-netns);
    ``result`` gets its exit code, its JSON counts and its stderr."""

    @contextlib.contextmanager
    def side(ctx: BenchContext) -> Iterator[None]:
        cmd = [*ctx.prefix, sys.executable, str(EXAMPLE), *args(ctx)]
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            yield
        finally:
            try:
                out, err = proc.communicate(timeout=60)
            except subprocess.TimeoutExpired:
                proc.kill()
                out, err = proc.communicate()
            result["code"] = proc.returncode
            result["stderr"] = err
            lines = [ln for ln in out.splitlines() if ln.startswith("{")]
            result["counts"] = json.loads(lines[-1]) if lines else None

    return side


def external_run(
    out: Path, interface: str, channel: str, sidecar: Sidecar | None, scn: Scenario | None = None
) -> BenchResult:
    scn = (
        scn
        if scn is not None
        else scenario(extra={"bus.external": ["vcu"], "controller.kind": "stanley"})
    )
    return run_bench(
        scn,
        out_dir=out,
        base_dir=SCENARIO.parent,
        interface=interface,
        channel=channel,
        include_timing=False,
        sidecar=sidecar,
    )


def same_numbers(a: dict[str, Any], b: dict[str, Any]) -> list[str]:
    """The metrics keys (outside :data:`DIFFER`) whose values differ; the fault account and
    the frame counts (all but HB_VCU) too."""
    diff = [k for k in sorted(set(a) | set(b) - DIFFER) if k not in DIFFER and a.get(k) != b.get(k)]
    fa, fb = dict(a["faults"]), dict(b["faults"])
    for f in (fa, fb):
        f.pop("command_fallbacks", None)
        f.pop("state_holds", None)
    if fa != fb:
        diff.append("faults")
    na = {k: v for k, v in a["bus"]["frames_by_name"].items() if k != "HB_VCU"}
    nb = {k: v for k, v in b["bus"]["frames_by_name"].items() if k != "HB_VCU"}
    if na != nb:
        diff.append("bus.frames_by_name")
    return diff


def log_without_vcu_heartbeats(log: Path) -> list[str]:
    """bus.log's lines minus HB_VCU (0x701): the external VCU's announcement differs."""
    return [ln for ln in log.read_text(encoding="ascii").splitlines() if " 701#" not in ln]
