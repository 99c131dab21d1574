"""Shipped scenarios load; dump -> load round-trips; overrides; trace-file resolution."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import yaml
from pydantic import BaseModel

from hilbench.scenario import (
    SCENARIOS_DIR,
    Scenario,
    dump_scenario,
    load_scenario,
    parse_override,
    resolve_trace_file,
    scenario_from_text,
)
from tests.helpers import SCENARIOS

SHIPPED = sorted(SCENARIOS.glob("*.yaml"))
REQUIRED = {
    "paper-dlc-120.yaml",
    "paper-dlc-120-nodelay.yaml",
    "paper-dlc-120-um-ampc.yaml",
    "followable-dlc-80.yaml",
    "tanh-dlc-72.yaml",
}


def test_required_scenarios_are_shipped() -> None:
    assert SCENARIOS_DIR.resolve() == SCENARIOS
    assert {p.name for p in SHIPPED} >= REQUIRED


@pytest.mark.parametrize("path", SHIPPED, ids=[p.name for p in SHIPPED])
def test_shipped_scenario_loads_and_round_trips(path: Path) -> None:
    text = path.read_text(encoding="utf-8")
    assert text.startswith("#"), "each shipped scenario starts with a comment saying what it is"
    s = load_scenario(path)
    assert s.name == path.stem
    dumped = dump_scenario(s)
    assert scenario_from_text(dumped, source="dump") == s
    assert dump_scenario(scenario_from_text(dumped, source="dump")) == dumped


def test_paper_scenarios_content() -> None:
    base = load_scenario(SCENARIOS / "paper-dlc-120.yaml")
    assert (base.speed_kmh, base.ts_s, base.seed) == (120.0, 0.02, 1)
    assert base.track.kind == "iso3888-centreline"
    assert base.controller.kind == "mpc"
    assert (base.delay.kind, base.delay.peak_ts) == ("gaussian", 3)
    assert base.delay.peak(base.ts_s) == pytest.approx(0.06)

    nodelay = load_scenario(SCENARIOS / "paper-dlc-120-nodelay.yaml")
    assert nodelay.delay.kind == "none"
    assert (
        nodelay.model_copy(
            update={
                "name": base.name,
                "description": base.description,
                "delay": base.delay,
                "sbw": base.sbw,
            }
        )
        == base
    )

    um = load_scenario(SCENARIOS / "paper-dlc-120-um-ampc.yaml")
    assert um.controller.kind == "um-ampc" and um.controller.constraints.enabled is True
    assert um.delay == base.delay and um.track == base.track and um.seed == base.seed
    assert (
        um.model_copy(
            update={
                "name": base.name,
                "description": base.description,
                "controller": base.controller,
                "sbw": base.sbw,
            }
        )
        == base
    )

    follow = load_scenario(SCENARIOS / "followable-dlc-80.yaml")
    assert (follow.track.kind, follow.speed_kmh, follow.delay.kind, follow.controller.kind) == (
        "iso3888-followable",
        80.0,
        "none",
        "mpc",
    )
    tanh = load_scenario(SCENARIOS / "tanh-dlc-72.yaml")
    assert (tanh.track.kind, tanh.speed_kmh) == ("tanh", 72.0)


def _keys(model: type[BaseModel], data: dict[str, Any]) -> None:
    assert list(data) == list(model.model_fields)  # every field, in model order
    for name, info in model.model_fields.items():
        ann = info.annotation
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            _keys(ann, data[name])


def test_dump_has_every_field_in_model_order() -> None:
    dumped = dump_scenario(Scenario())
    _keys(Scenario, yaml.safe_load(dumped))
    assert dumped == dump_scenario(Scenario())
    assert dumped.endswith("\n")


@pytest.mark.parametrize(
    "name", ["1e5", "no", "on", "null", "~", "010", "2020-01-01", "-.inf", "a: b", "Zürich\nx", ""]
)
def test_strings_that_look_like_other_types_round_trip(name: str) -> None:
    s = Scenario(name=name, description=name)
    back = scenario_from_text(dump_scenario(s), source="dump")
    assert back == s and back.name == name


def test_yaml_12_scalars() -> None:
    s = scenario_from_text(
        "name: no\ndescription: 2020-01-01\ncontroller:\n  osqp:\n    eps_abs: 1e-7\n"
        "    eps_rel: 2.5E-5\n    polish: true\n",
        source="t",
    )
    assert s.name == "no" and s.description == "2020-01-01"
    assert s.controller.osqp.eps_abs == 1e-7 and s.controller.osqp.eps_rel == 2.5e-5
    assert s.controller.osqp.polish is True


def test_utf8_bom_is_accepted(tmp_path: Path) -> None:
    path = tmp_path / "bom.yaml"
    path.write_bytes(b"\xef\xbb\xbfseed: 4\n")
    assert load_scenario(path).seed == 4


def test_overrides(tmp_path: Path) -> None:
    path = tmp_path / "s.yaml"
    path.write_text("seed: 1\ndelay:\n  kind: gaussian\n  peak_ts: 3\n")
    overrides: dict[str, object] = {
        "seed": 7,
        "delay.peak_ts": 1,
        "controller.horizon.np_max": 40,  # creates blocks absent from the file
        "track": {"kind": "tanh"},  # replaces a whole block
    }
    s = load_scenario(path, overrides=overrides)
    assert s.seed == 7 and s.delay.peak_ts == 1 and s.delay.kind == "gaussian"
    assert s.controller.horizon.np_max == 40 and s.track.kind == "tanh"
    assert overrides["track"] == {"kind": "tanh"}  # not mutated
    assert load_scenario(path).seed == 1


def test_parse_override() -> None:
    assert parse_override("delay.peak_ts=2") == ("delay.peak_ts", 2)
    assert parse_override(" controller.kind = um-ampc ") == ("controller.kind", "um-ampc")
    assert parse_override("controller.osqp.eps_abs=1e-5") == ("controller.osqp.eps_abs", 1e-5)
    assert parse_override("duration_s=null") == ("duration_s", None)
    assert parse_override("name='42'") == ("name", "42")
    s = scenario_from_text("seed: 1\n", source="t", overrides=dict([parse_override("seed=9")]))
    assert s.seed == 9


def test_trace_file_inside_scenario_tree(tmp_path: Path) -> None:
    (tmp_path / "traces").mkdir()
    trace = tmp_path / "traces" / "t.txt"
    trace.write_text("0.01\n0.02\n")
    path = tmp_path / "s.yaml"
    path.write_text("delay:\n  kind: trace\n  trace_file: traces/t.txt\n")
    s = load_scenario(path)
    assert resolve_trace_file(s, path) == trace.resolve()
    # '..' that stays inside the tree is fine; an absolute path inside it too
    path.write_text("delay:\n  kind: trace\n  trace_file: traces/../traces/t.txt\n")
    assert resolve_trace_file(load_scenario(path), path) == trace.resolve()
    path.write_text(f"delay:\n  kind: trace\n  trace_file: {trace}\n")
    assert resolve_trace_file(load_scenario(path), path) == trace.resolve()


def test_trace_file_from_repo_scenarios_dir(tmp_path: Path) -> None:
    path = tmp_path / "s.yaml"
    target = (SCENARIOS_DIR / "paper-dlc-120.yaml").resolve()  # any file in scenarios/
    path.write_text(f"delay:\n  kind: trace\n  trace_file: {target}\n")
    assert resolve_trace_file(load_scenario(path), path) == target
    path.write_text("delay:\n  kind: trace\n  trace_file: paper-dlc-120.yaml\n")
    assert resolve_trace_file(load_scenario(path), path) == target
