"""Hard edges of the plugin door (issue 26): a plugin's exit at any point is a failed run
(exit 1, a partial ``complete: false`` run directory), never exit 0 with nothing written; a
step result that is not an angle is contained and counted, never sent, never full lock, never
a traceback (in process and from a pool worker)."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest

from hilbench.control.plugin import NOT_AN_ANGLE_RAD, PluginExitError
from hilbench.scenario import load_scenario
from hilbench.sim.runner import simulate
from tests.edges import assert_clean, assert_one_error, hilbench_cli, leftovers

from .conftest import write_scenario
from .edge_plugins import GOOD, JUNK

EDGE = "tests.plugins.edge_plugins:edge"
U_MAX = math.radians(10.0)
FROM = 5


def _cmds(run: Path) -> list[float]:
    with (run / "trace.csv").open(encoding="utf-8") as f:
        return [float(r["cmd"]) for r in csv.DictReader(f)]


def _metrics(run: Path) -> dict[str, object]:
    data: dict[str, object] = json.loads((run / "metrics.json").read_text(encoding="utf-8"))
    return data


@pytest.mark.parametrize("what", sorted(JUNK))
def test_junk_results_are_held_and_counted(tmp_path: Path, what: str) -> None:
    path = write_scenario(
        tmp_path, plugin=EDGE, params=f"{{what: '{what}', from_step: {FROM}}}", duration=1.0
    )
    res = simulate(load_scenario(path), out_dir=tmp_path / "run", include_timing=False)
    guard = res.metrics["controller_guard"]
    assert isinstance(guard, dict)
    assert guard["replaced"] == res.steps - FROM == res.metrics["solver_failures"]
    assert str(guard["first_error"]).startswith(f"step {FROM}: ")
    assert "\n" not in str(guard["first_error"])
    cmds = _cmds(tmp_path / "run")
    assert all(math.isfinite(c) and abs(c) <= U_MAX + 1e-9 for c in cmds)
    assert all(c == cmds[FROM - 1] for c in cmds[FROM:])  # held: never full lock
    assert abs(cmds[FROM - 1]) < U_MAX  # the held command is not itself the limit
    assert res.metrics["complete"] is True


@pytest.mark.parametrize("what", sorted(GOOD))
def test_real_numbers_are_angles(tmp_path: Path, what: str) -> None:
    path = write_scenario(tmp_path, plugin=EDGE, params=f"{{what: '{what}'}}", duration=1.0)
    res = simulate(load_scenario(path), include_timing=False)
    guard = res.metrics["controller_guard"]
    assert isinstance(guard, dict) and guard["replaced"] == 0


def test_the_not_an_angle_bound_is_a_half_turn() -> None:
    assert math.isclose(NOT_AN_ANGLE_RAD, math.pi)


def test_a_float_that_exits_is_a_failed_run_in_process(tmp_path: Path) -> None:
    path = write_scenario(tmp_path, plugin=EDGE, params="{what: float_exits}", duration=1.0)
    with pytest.raises(PluginExitError, match=r"sys.exit\(4\) in step 5"):
        simulate(load_scenario(path), out_dir=tmp_path / "run")
    m = _metrics(tmp_path / "run")
    assert m["complete"] is False and m["samples"] == 5


EXITS = [
    ("factory", "0", 0),
    ("factory", "null", 0),
    ("reset", "0", 0),
    ("step", "0", 10),
    ("step", "3", 10),
    ("step", "null", 10),
    ("step", "bye", 10),
]


@pytest.mark.parametrize(("at", "code", "samples"), EXITS)
def test_sim_plugin_exit_is_a_failed_run(tmp_path: Path, at: str, code: str, samples: int) -> None:
    path = write_scenario(tmp_path, plugin=EDGE, params=f"{{at: {at}, code: {code}}}")
    res = hilbench_cli("sim", path, "-o", "run", "-q", cwd=tmp_path)
    assert_one_error(res, "controller.plugin", "sys.exit", rc=1)
    m = _metrics(tmp_path / "run")
    assert m["complete"] is False and m["samples"] == samples
    assert "sys.exit" in str(m["failure"])
    assert leftovers(tmp_path) == []


def test_sim_plugin_exit_on_import_is_a_failed_run(tmp_path: Path) -> None:
    path = write_scenario(tmp_path, plugin="tests.plugins.exit_on_import:factory")
    res = hilbench_cli("sim", path, "-o", "run", "-q", cwd=tmp_path)
    assert_one_error(res, "controller.plugin", "sys.exit(3)", "imported", rc=1)
    m = _metrics(tmp_path / "run")
    assert m["complete"] is False and m["samples"] == 0
    assert leftovers(tmp_path) == []


@pytest.mark.parametrize("jobs", ["1", "2"])
@pytest.mark.parametrize("at", ["import", "factory", "reset", "step", "float"])
def test_compare_plugin_exit_is_a_failed_run(tmp_path: Path, at: str, jobs: str) -> None:
    spec = "tests.plugins.exit_on_import:factory" if at == "import" else EDGE
    params = {"import": "", "float": "{what: float_exits}"}.get(at, f"{{at: {at}}}")
    path = write_scenario(tmp_path, kind="stanley", plugin=None, params=params, fast=True)
    res = hilbench_cli(
        "compare", path, "--controllers", f"plugin:{spec}", "--distributions", "gaussian",
        "--peaks", "3", "--seeds", "2", "-j", jobs, "-o", "cmp", "-q", cwd=tmp_path,
    )  # fmt: skip
    assert_one_error(res, "controller.plugin", "sys.exit", rc=1)
    failed = sorted((tmp_path / "cmp" / "failed").iterdir())
    assert failed, "no partial run directory"
    for run in failed:
        m = _metrics(run)
        assert m["complete"] is False and "sys.exit" in str(m["failure"])
    assert not (tmp_path / "cmp" / "results.json").exists()
    assert leftovers(tmp_path) == []


@pytest.mark.parametrize("what", ["str", "huge_int", "float_raises", "out_np_str"])
def test_junk_from_a_pool_worker_is_contained(tmp_path: Path, what: str) -> None:
    params = f"{{what: '{what}'}}"
    path = write_scenario(tmp_path, kind="stanley", plugin=None, params=params, fast=True)
    res = hilbench_cli(
        "compare", path, "--controllers", f"plugin:{EDGE}", "--distributions", "gaussian",
        "--peaks", "3", "--seeds", "2", "-j", "2", "-o", "cmp", "-q", "--no-svg", cwd=tmp_path,
    )  # fmt: skip
    assert res.rc == 0, res.err[-2000:]
    assert "Traceback" not in res.err
    doc = json.loads((tmp_path / "cmp" / "results.json").read_text(encoding="utf-8"))
    for run in doc["runs"]:
        guard = run["metrics"]["controller_guard"]
        assert guard["replaced"] == run["steps"] > 0
    assert_clean(tmp_path)
