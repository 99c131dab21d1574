"""Entry points: ``python -m hilbench``, ``--version``, shell completion, ``export`` via the CLI."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from typer.testing import CliRunner

from hilbench import __version__
from hilbench.cli.app import app
from tests.helpers import ROOT


def test_python_m_hilbench_version() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "hilbench", "--version"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=60,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == f"hilbench {__version__}"


def test_completion_is_enabled() -> None:
    runner = CliRunner()
    help_text = runner.invoke(app, ["--help"]).output
    assert "--install-completion" in help_text and "--show-completion" in help_text
    # naming the shell, not detecting it from the process tree (which depends on how the
    # suite was started); typer takes the shell name only with detection off
    script = subprocess.run(
        [sys.executable, "-m", "hilbench", "--show-completion", "bash"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=60,
        check=False,
        env={**os.environ, "_TYPER_COMPLETE_TEST_DISABLE_SHELL_DETECTION": "1"},
    )
    assert script.returncode == 0, script.stderr
    assert "_HILBENCH_COMPLETE=complete_bash" in script.stdout
    env = {"_HILBENCH_COMPLETE": "complete_bash", "COMP_WORDS": "hilbench ex", "COMP_CWORD": "1"}
    assert runner.invoke(app, [], prog_name="hilbench", env=env).output.split() == ["export"]
    env["COMP_WORDS"], env["COMP_CWORD"] = "hilbench export run.log --to ", "4"
    words = runner.invoke(app, [], prog_name="hilbench", env=env).output.split()
    assert words == ["blf", "asc", "csv", "mf4"]


def test_export_command(bench_log: Path, tmp_path: Path) -> None:
    runner = CliRunner()
    out = tmp_path / "x.asc"
    res = runner.invoke(app, ["export", str(bench_log), "--to", "asc", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "channel 1 = vcan0" in res.output and out.is_file()
    res = runner.invoke(app, ["export", str(bench_log), "--to", "csv", "-d", "-o", "-", "-q"])
    assert res.exit_code == 0
    assert res.stdout.startswith("timestamp_s,t_s,channel,interface,id,")
    res = runner.invoke(
        app, ["export", "-", "--to", "asc", "-o", "-", "-q"], input=bench_log.read_text()
    )
    assert res.exit_code == 0 and res.stdout.startswith("date ")
    res = runner.invoke(app, ["export", str(bench_log), "--to", "blf", "-o", "-"])
    assert res.exit_code == 2 and "binary" in res.output
    res = runner.invoke(app, ["export", str(tmp_path / "none.log"), "--to", "asc"])
    # a log the user names that is not there is the user's fault (docs/faults.md, exit codes)
    assert res.exit_code == 2 and "no such file" in res.output
