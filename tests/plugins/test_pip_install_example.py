"""The example plugin package installs with pip like any package, and its entry point makes
``controller.plugin: example-pure-pursuit`` and ``compare --controllers`` find it.

Builds the package in ``examples/hilbench-example-controller`` with pip (build isolation, as a
user's ``pip install ./examples/...`` does), installs it with ``--no-deps`` into a fresh venv,
and runs ``hilbench sim`` and ``hilbench compare`` in that venv from another directory.  The
venv reads its dependencies (and this checkout's hilbench) through a ``.pth`` file of plain
paths, as tests/scripts/test_wheel.py does, so no other install is needed; the plugin itself
is only in the venv, found through its installed ``entry_points.txt``.
"""

from __future__ import annotations

import json
import os
import site
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from tests.helpers import ROOT

EXAMPLE = ROOT / "examples" / "hilbench-example-controller"

pytestmark = pytest.mark.slow

SCENARIO = """\
name: pip-plugin
seed: 1
speed_kmh: 60.0
ts_s: 0.04
duration_s: 4.0
track:
  kind: iso3888-followable
controller:
  kind: plugin
  plugin: example-pure-pursuit
delay:
  kind: none
"""


def _run(cmd: list[str], cwd: Path, env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run(
        cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=600, check=False
    )
    assert proc.returncode == 0, f"{cmd}\n{proc.stdout}\n{proc.stderr}"
    return proc


def test_pip_installed_example_runs_by_entry_point_name(tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["HILBENCH_KERNELS"] = "python"  # the venv's processes need not compile anything
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", str(venv)], tmp_path, env)
    py = venv / "bin" / "python"
    purelib = _run(
        [str(py), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"], tmp_path, env
    ).stdout.strip()
    deps = [str(ROOT), sysconfig.get_path("purelib"), *site.getsitepackages()]
    Path(purelib, "hilbench-test-deps.pth").write_text(
        "\n".join(dict.fromkeys(deps)) + "\n", encoding="utf-8"
    )
    pip = [sys.executable, "-m", "pip", "--python", str(py)]
    _run([*pip, "install", "-q", "--no-deps", str(EXAMPLE)], tmp_path, env)
    dist = list(Path(purelib).glob("hilbench_example_controller-*.dist-info"))
    assert dist and "example-pure-pursuit" in (dist[0] / "entry_points.txt").read_text()
    work = tmp_path / "work"
    work.mkdir()
    (work / "pip-plugin.yaml").write_text(SCENARIO, encoding="utf-8")
    hb = [str(py), "-m", "hilbench"]
    _run([*hb, "sim", "pip-plugin.yaml", "--out", "sim", "--json"], work, env)
    metrics = json.loads((work / "sim" / "metrics.json").read_text())
    assert metrics["samples"] == 100 and metrics["solver_failures"] == 0
    assert metrics["tracking_error_m"]["mean"] < 0.5  # it steered along the path
    compare = ["compare", "pip-plugin.yaml", "--controllers", "mpc,example-pure-pursuit"]
    compare += ["--distributions", "gaussian", "--peaks", "1", "--seeds", "2", "--workers", "1"]
    _run([*hb, *compare, "--out", "cmp", "--no-svg"], work, env)
    table = (work / "cmp" / "results.md").read_text()
    assert "example-pure-pursuit" in table
