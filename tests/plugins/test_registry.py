"""One registry: built-ins, module:attr, entry points; every failure is one line, exit 2."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from hilbench.cli.app import app
from hilbench.control.plugin import PluginError, entry_point_names, load_factory
from hilbench.control.predictive import PredictiveController
from hilbench.control.registry import BUILTINS, build_controller
from hilbench.core.build import build_vcu
from hilbench.errors import ConfigError
from hilbench.scenario import load_scenario
from hilbench.sim.runner import simulate

from .conftest import example_entry_points, write_scenario


@pytest.mark.parametrize(
    ("spec", "phrase"),
    [
        ("no_such_module_xyz:f", "cannot import 'no_such_module_xyz' (ModuleNotFoundError"),
        ("tests.plugins.faulty:nope", "module 'tests.plugins.faulty' has no 'nope'"),
        ("tests.plugins.faulty:NOT_CALLABLE", "expected a callable factory, got int"),
        ("no-such-entry-point", "entry point of group hilbench.controllers"),
        (":f", "expected package.module:factory"),
    ],
)
def test_a_plugin_that_cannot_load_is_one_typed_error(spec: str, phrase: str) -> None:
    with pytest.raises(PluginError) as err:
        load_factory(spec)
    msg = str(err.value)
    assert msg.startswith(f"controller.plugin: {spec!r}: ") and "\n" not in msg
    assert phrase in msg, msg


def test_factory_that_returns_no_controller(tmp_path: Path) -> None:
    scn = load_scenario(write_scenario(tmp_path, plugin="tests.plugins.faulty:not_a_controller"))
    with pytest.raises(PluginError, match=r"reset\(\) and step\(state, feedback\), got int"):
        build_vcu(scn)


@pytest.mark.parametrize(
    ("params", "field"),
    [
        ("{gain: -1}", "controller.params.gain: Input should be greater than 0, got -1"),
        ("{gain: 1, typo: 2}", "controller.params.typo: Extra inputs are not permitted, got 2"),
    ],
)
def test_a_factorys_own_validation_names_the_field(tmp_path: Path, params: str, field: str) -> None:
    path = write_scenario(tmp_path, plugin="tests.plugins.faulty:strict", params=params)
    with pytest.raises(ConfigError) as err:
        build_vcu(load_scenario(path))
    assert str(err.value) == field
    res = CliRunner().invoke(app, ["sim", str(path), "--quiet"])
    assert res.exit_code == 2, res.output
    assert field in res.output and "Traceback" not in res.output


def test_builtin_baseline_params_are_validated_too(tmp_path: Path) -> None:
    path = write_scenario(tmp_path, kind="stanley", plugin=None, params="{k: 0}")
    with pytest.raises(ConfigError, match=r"^controller.params.k: Input should be greater"):
        build_vcu(load_scenario(path))


def test_plugin_kind_needs_a_plugin(tmp_path: Path) -> None:
    path = write_scenario(tmp_path, plugin=None)
    res = CliRunner().invoke(app, ["sim", str(path), "--quiet"])
    assert res.exit_code == 2
    assert "controller: expected consistent settings, got: kind 'plugin' needs plugin" in (
        res.output.replace("\n", " ")
    )


def test_a_builtin_name_as_plugin_is_the_builtin_behind_the_guard(tmp_path: Path) -> None:
    base = write_scenario(tmp_path, kind="stanley", plugin=None, duration=2.0)
    plug = write_scenario(tmp_path, plugin="stanley", duration=2.0, name="p.yaml")
    a = simulate(load_scenario(base), include_timing=False).metrics
    b = simulate(load_scenario(plug), include_timing=False).metrics
    assert a["controller"] == "stanley" and b["controller"] == "plugin:stanley"
    assert b["tracking_error_m"] == a["tracking_error_m"]
    assert "controller_guard" not in a
    assert b["controller_guard"]["faults"] == {  # type: ignore[index]
        "raised": 0,
        "non_finite": 0,
        "out_of_range": 0,
        "overrun": 0,
    }


def test_every_builtin_builds(tmp_path: Path) -> None:
    scn = load_scenario(write_scenario(tmp_path, kind="mpc", plugin=None))
    mpc = build_vcu(scn).controller
    assert isinstance(mpc, PredictiveController)
    for name in BUILTINS:
        cfg = scn.controller.model_copy(update={"kind": name})
        ctl = build_controller(cfg, track=mpc.track, params=mpc.params, ts=scn.ts_s, mu=0.85)
        assert ctl.name == name
        assert callable(ctl.step) and ctl.failures == 0


def test_entry_point_is_found_by_name(example_installed: Path, tmp_path: Path) -> None:
    assert set(example_entry_points()) <= set(entry_point_names())
    path = write_scenario(tmp_path, plugin="example-pure-pursuit", duration=3.0)
    res = CliRunner().invoke(app, ["sim", str(path), "--quiet", "--json"])
    assert res.exit_code == 0, res.output
    m = json.loads(res.output)
    assert m["controller"] == "plugin:example-pure-pursuit"


def test_run_refuses_a_bad_plugin_before_writing(tmp_path: Path) -> None:
    path = write_scenario(tmp_path, plugin="tests.plugins.faulty:nope")
    out = tmp_path / "run"
    res = CliRunner().invoke(app, ["run", str(path), "-i", "virtual", "--out", str(out)])
    assert res.exit_code == 2, res.output
    assert "controller.plugin: 'tests.plugins.faulty:nope': module" in res.output
    assert not out.exists()
