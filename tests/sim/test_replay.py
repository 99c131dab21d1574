"""hilbench replay reproduces a bench run's metrics from its bus.log alone."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from hilbench.cli.app import app

SCEN = Path(__file__).resolve().parents[2] / "scenarios" / "paper-dlc-120.yaml"
RUN_ONLY = {"bus", "complete", "faults", "relaxations", "deadline_misses"}


def test_replay_reproduces_the_runs_metrics(tmp_path: Path) -> None:
    runner = CliRunner()
    run_dir = tmp_path / "run"
    res = runner.invoke(app, ["run", str(SCEN), "--out", str(run_dir), "-i", "virtual", "--quiet"])
    assert res.exit_code == 0, res.output
    res = runner.invoke(app, ["replay", str(run_dir / "bus.log"), "--quiet"])
    assert res.exit_code == 0, res.output
    ran = json.loads((run_dir / "metrics.json").read_text())
    replayed = json.loads((run_dir / "replay" / "metrics.json").read_text())
    keys = (set(ran) | set(replayed)) - RUN_ONLY
    assert {k for k in keys if ran.get(k) != replayed.get(k)} == set()
    assert ran["samples"] > 300
    assert (run_dir / "replay" / "trace.csv").read_bytes() == (run_dir / "trace.csv").read_bytes()


def test_replay_without_scenario_is_a_clear_error(tmp_path: Path) -> None:
    log = tmp_path / "bus.log"
    log.write_text("(1700000000.000000) vcan0 123#00\n")
    res = CliRunner().invoke(app, ["replay", str(log)])
    assert res.exit_code == 2
    assert "scenario.yaml" in res.output
