"""The vcan tier's one run of the paper's scenario on vcan0, shared by every test that reads it.

It is the README's command, run as written (``.venv/bin/hilbench run
scenarios/paper-dlc-120.yaml -i socketcan -c vcan0``: three node processes and a recorder,
default readiness settings) from a scratch directory that links the repository's ``.venv`` and
``scenarios/`` (so the README's relative paths resolve and ``runs/`` does not land in the
checkout), with can-utils' ``candump -L vcan0`` recording beside it as the independent witness
(moved into the run directory afterwards).
A run of the paper's scenario costs minutes in the software-emulated VM; the README test, the
witness tests (candump, canplayer, log2asc, cantools) and the bench-vs-simulation tests of
tests/nodes (socketcan, seed 1: the scenario's own seed) all read this one run.
"""

from __future__ import annotations

import json
import os
import shlex
import shutil
import signal
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

from hilbench.nodes import BenchResult
from tests.helpers import ROOT

#: what the README run writes into (the CLI's default run directory name)
RUN_DIR = Path("runs") / "paper-dlc-120-run-1"


@dataclass
class ReadmeRun:
    proc: subprocess.CompletedProcess[str]
    result: BenchResult
    candump_log: Path


def readme_command() -> list[str]:
    """The README's ``hilbench run ... -c vcan0`` line, split as a shell would."""
    lines = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
    hits = [
        ln.strip()
        for ln in lines
        if ln.strip().startswith(".venv/bin/hilbench run ") and ln.strip().endswith("-c vcan0")
    ]
    assert hits, "README.md has no `hilbench run ... -c vcan0` line"
    return shlex.split(hits[0])


_cache: dict[str, ReadmeRun] = {}


def install_env() -> dict[str, str]:
    """The environment of the README run, for it and for anything that must match it (a
    replay of its log): the kernels the install has, whatever ``HILBENCH_KERNELS`` the
    caller's environment holds (``metrics.json`` records which kernels ran), and the guest's
    own code, not the venv's editable install, when ``PYTHONPATH`` names a checkout."""
    env = {**os.environ, "COLUMNS": "120"}
    env.pop("HILBENCH_KERNELS", None)
    env.setdefault("PYTHONPATH", str(ROOT))
    return env


def readme_run(base: Path) -> ReadmeRun:
    """The run (once per session; ``base``: an empty scratch directory for the first call)."""
    if "run" in _cache:
        return _cache["run"]
    if shutil.which("candump") is None:
        pytest.fail("can-utils' candump is not installed (scripts/vm/setup.sh installs it)")
    base.mkdir(parents=True, exist_ok=True)
    for name in (".venv", "scenarios"):
        (base / name).symlink_to(ROOT / name)
    env = install_env()
    log = base / "candump.log"
    with log.open("w") as fh:
        dump = subprocess.Popen(["candump", "-L", "vcan0"], stdout=fh)
        time.sleep(0.5)
        try:
            proc = subprocess.run(
                readme_command(),
                cwd=base,
                env=env,
                capture_output=True,
                text=True,
                check=False,  # no wall-clock limit: the bench fails by itself on a stall
            )
        finally:
            time.sleep(0.5)
            dump.send_signal(signal.SIGINT)
            dump.wait(10)
    run_dir = base / RUN_DIR
    metrics_file = run_dir / "metrics.json"
    if proc.returncode != 0 or not metrics_file.exists():
        pytest.fail(
            f"the README's vcan0 run failed (exit {proc.returncode}):\n"
            + proc.stdout[-3000:]
            + proc.stderr[-3000:]
        )
    # beside the run's files: `hilbench replay` of it finds vcu.csv there, as for bus.log
    log = Path(shutil.move(log, run_dir / "candump.log"))
    stats = {
        f.stem.removeprefix("node-"): json.loads(f.read_text(encoding="utf-8"))
        for f in run_dir.glob("node-*.json")
    }
    result = BenchResult(
        metrics=json.loads(metrics_file.read_text(encoding="utf-8")),
        out_dir=run_dir,
        interface="socketcan",
        channel="vcan0",
        node_stats=stats,
    )
    _cache["run"] = ReadmeRun(proc, result, log)
    return _cache["run"]
