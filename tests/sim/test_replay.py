"""hilbench replay reproduces a bench run's metrics from its bus.log alone."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from hilbench.cli.app import app
from tests.helpers import PAPER

RUN_ONLY = {"bus", "complete", "faults", "relaxations", "deadline_misses"}


@pytest.mark.slow
def test_replay_reproduces_the_runs_metrics(tmp_path: Path) -> None:
    runner = CliRunner()
    run_dir = tmp_path / "run"
    res = runner.invoke(app, ["run", str(PAPER), "--out", str(run_dir), "-i", "virtual", "--quiet"])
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


def _shuffled_within_periods(lines: list[str], ids: dict[str, int]) -> list[str]:
    """The log with every period's VCU command and SBW reports moved before its VEH_* state
    frames: what a reader of vcan on a multi-CPU kernel can see (frames of different senders
    handled on different CPUs)."""
    early = {
        ids[n] for n in ("VCU_TargetAngle", "SBW_Status", "SBW_StatusEcho", "SBW_StatusMailbox")
    }
    state = {ids[n] for n in ("VEH_Stamp", "VEH_Position", "VEH_Heading", "VEH_Velocity")}
    out: list[str] = []
    group_start = 0  # where the current run of state frames began in ``out``
    for line in lines:
        ident = int(line.split()[2].split("#")[0], 16)
        if ident in state:
            if not out or int(out[-1].split()[2].split("#")[0], 16) not in state:
                group_start = len(out)
            out.append(line)
        elif ident in early:
            out.insert(group_start, line)
            group_start += 1
        else:
            out.append(line)
    return out


def test_replay_is_not_misled_by_frames_out_of_order(tmp_path: Path) -> None:
    from hilbench.bus.codec import load_database
    from hilbench.nodes.finalize import decode_run
    from hilbench.scenario import dump_scenario, load_scenario

    runner = CliRunner()
    run_dir = tmp_path / "run"
    short = tmp_path / "short.yaml"
    short.write_text(dump_scenario(load_scenario(PAPER, overrides={"duration_s": 1.5})))
    res = runner.invoke(app, ["run", str(short), "--out", str(run_dir), "-i", "virtual", "--quiet"])
    assert res.exit_code == 0, res.output
    ids = {m.name: m.frame_id for m in load_database().messages}
    lines = (run_dir / "bus.log").read_text().splitlines()
    moved = _shuffled_within_periods(lines, ids)
    assert sorted(moved) == sorted(lines) and moved != lines
    log = tmp_path / "moved.log"
    log.write_text("\n".join(moved) + "\n")
    out = tmp_path / "decoded"
    out.mkdir()
    scn = load_scenario(run_dir / "scenario.yaml")
    m_moved, _ = decode_run(
        log, scn, out_dir=out, vcu_csv=run_dir / "vcu.csv", include_timing=False
    )
    m_orig, _ = decode_run(
        run_dir / "bus.log", scn, out_dir=None, vcu_csv=run_dir / "vcu.csv", include_timing=False
    )
    keys = set(m_orig) - RUN_ONLY - {"solver_ms", "tau_recovery"}
    assert {k for k in keys if m_orig[k] != m_moved[k]} == set()
    assert isinstance(m_moved["samples"], int) and m_moved["samples"] > 50
    assert (out / "trace.csv").read_bytes() == (run_dir / "trace.csv").read_bytes()
