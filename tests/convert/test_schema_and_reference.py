"""``hilbench schema`` JSON and the generated scenario reference (must be up to date)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from hilbench.cli.app import app
from hilbench.scenario.model import ControllerConfig, Scenario
from hilbench.scenario.reference import (
    REFERENCE_DOC,
    collect_blocks,
    render_scenario_reference,
    unit_of,
)
from hilbench.scenario.schema import scenario_schema_text
from tests.helpers import ROOT

SCRIPT = ROOT / "scripts" / "gen_scenario_reference.py"


def test_schema_command_prints_json_with_every_top_level_field() -> None:
    res = CliRunner().invoke(app, ["schema"])
    assert res.exit_code == 0, res.output
    schema = json.loads(res.output)
    assert set(schema["properties"]) == set(Scenario.model_fields)
    assert schema["additionalProperties"] is False
    assert schema["$schema"].endswith("2020-12/schema")
    assert "ControllerConfig" in schema["$defs"]
    assert set(schema["$defs"]["ControllerConfig"]["properties"]) == set(
        ControllerConfig.model_fields
    )
    # stable: sorted keys, same text every time
    assert res.output == json.dumps(schema, indent=2, sort_keys=True, ensure_ascii=False) + "\n"
    assert res.output == scenario_schema_text()


def test_schema_out_file(tmp_path: Path) -> None:
    out = tmp_path / "scenario.schema.json"
    res = CliRunner().invoke(app, ["schema", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert out.read_text() == scenario_schema_text()


def test_committed_scenario_reference_is_up_to_date() -> None:
    assert REFERENCE_DOC.read_text(encoding="utf-8") == render_scenario_reference(), (
        "docs/scenario-reference.md is out of date: run "
        ".venv/bin/python scripts/gen_scenario_reference.py"
    )


def test_reference_lists_every_field_with_units_and_ranges() -> None:
    text = render_scenario_reference()
    paths = []
    for block in collect_blocks():
        for name in block.model.model_fields:
            paths.append(f"{block.path}.{name}" if block.path else name)
    assert len(paths) == len(set(paths)) > 80
    for path in paths:
        assert f"| `{path}` |" in text, path
    assert "| `ts_s` | float | s | `0.02` | [0.005, 0.1] |" in text
    assert "| `duration_s` | float or `null` | s | `null` | (0, 3600] |" in text
    assert "| `delay.peak_ts` | float or `null` | multiples of Ts | `null` | (0, 500] |" in text
    assert "| `controller.du_max_rad_per_s` | float | rad/s |" in text
    assert "Adaptive horizon of Eq. 8" in text  # block docstrings are included


def test_unit_suffixes() -> None:
    assert unit_of("speed_kmh") == "km/h"
    assert unit_of("du_max_rad_per_s") == "rad/s"
    assert unit_of("cf_n_per_rad") == "N/rad"
    assert unit_of("curvature_ref_per_m") == "1/m"
    assert unit_of("lead_in_m") == "m"
    assert unit_of("window", "sliding window length [samples]") == "samples"
    assert unit_of("mu") == "-"


@pytest.mark.parametrize("stale", [True, False])
def test_generator_check_exit_code(tmp_path: Path, stale: bool) -> None:
    out = tmp_path / "ref.md"
    out.write_text("old\n" if stale else render_scenario_reference())
    proc = subprocess.run(
        [sys.executable, str(SCRIPT), "--check", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert proc.returncode == (1 if stale else 0), proc.stderr


def test_schema_metrics_prints_the_run_metrics_schema(tmp_path: Path) -> None:
    from hilbench.metrics.model import RunMetrics
    from hilbench.metrics.schema import metrics_schema_text

    res = CliRunner().invoke(app, ["schema", "--metrics"])
    assert res.exit_code == 0, res.output
    assert res.output == metrics_schema_text()
    schema = json.loads(res.output)
    assert schema["title"] == "hilbench metrics"
    assert set(schema["properties"]) == set(RunMetrics.model_fields)
    assert schema["additionalProperties"] is False
    assert {"controller", "sections", "faults", "delay_s"} <= set(schema["required"])
    assert not {"bus", "relaxations", "tau_recovery", "realtime"} & set(schema["required"])
    out = tmp_path / "metrics.schema.json"
    res = CliRunner().invoke(app, ["schema", "--metrics", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert out.read_text() == metrics_schema_text()


def test_reference_lists_every_wall_clock_limit_with_the_code_s_defaults() -> None:
    from hilbench.nodes import readiness, recorder
    from hilbench.scenario import reference

    assert reference.READY_TIMEOUT_S == readiness.READY_TIMEOUT_S
    assert reference.DRAIN_QUIET_S == recorder.DRAIN_QUIET_S
    text = render_scenario_reference()
    section = text.split("## Wall-clock limits", 1)[1]
    bus = Scenario().bus
    guard = ControllerConfig().guard
    for field, default in (
        ("bus.stall_s", bus.stall_s),
        ("bus.stop_grace_s", bus.stop_grace_s),
        ("bus.external_start_s", bus.external_start_s),
        ("bus.external_timeout_s", bus.external_timeout_s),
        ("controller.guard.hang_s", guard.hang_s),
        ("controller.guard.budget_ts", guard.budget_ts),
    ):
        row = next(line for line in section.splitlines() if f"`{field}`" in line)
        assert f"`{default}`" in row, (field, row)
    assert "`hilbench run --ready-timeout`" in section and "`600` s" in section
