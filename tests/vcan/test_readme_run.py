"""The README's vcan0 command, run as written: ``.venv/bin/hilbench run
scenarios/paper-dlc-120.yaml -i socketcan -c vcan0`` (three node processes, default
readiness settings; it gave up after 30 s in a VM without KVM before readiness waited
for progress).  It runs from a scratch directory that links the repository's ``.venv`` and
``scenarios/``, so the relative paths of the README resolve and the run directory
(``runs/paper-dlc-120-run-1``) does not land in the checkout."""

from __future__ import annotations

import json
import os
import shlex
import subprocess
from pathlib import Path

import pytest

from tests.helpers import ROOT


def _readme_command() -> list[str]:
    lines = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
    hits = [
        ln.strip()
        for ln in lines
        if ln.strip().startswith(".venv/bin/hilbench run ") and ln.strip().endswith("-c vcan0")
    ]
    assert hits, "README.md has no `hilbench run ... -c vcan0` line"
    return shlex.split(hits[0])


@pytest.mark.timeout(2400)  # one whole bench run under software emulation
def test_readme_vcan0_run_passes_unmodified(tmp_path: Path) -> None:
    argv = _readme_command()
    assert argv == [
        ".venv/bin/hilbench",
        "run",
        "scenarios/paper-dlc-120.yaml",
        "-i",
        "socketcan",
        "-c",
        "vcan0",
    ]
    for name in (".venv", "scenarios"):
        (tmp_path / name).symlink_to(ROOT / name)
    env = {**os.environ, "COLUMNS": "120"}
    # the guest's own code, not the venv's editable install, when PYTHONPATH names a checkout
    env.setdefault("PYTHONPATH", str(ROOT))
    proc = subprocess.run(
        argv, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=2400, check=False
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    run_dir = tmp_path / "runs" / "paper-dlc-120-run-1"
    assert "run directory" in proc.stdout
    metrics = json.loads((run_dir / "metrics.json").read_text(encoding="utf-8"))
    assert metrics["samples"] > 100
    assert (run_dir / "bus.log").stat().st_size > 100_000
