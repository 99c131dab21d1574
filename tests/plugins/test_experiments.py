"""A plugin in compare, sweep and tune, on the local process pool and on a Dask LocalCluster
(worker processes: each imports the plugin itself, by its name)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from hilbench.cli.app import app
from hilbench.errors import ConfigError
from hilbench.experiments.executors import DaskExecutor, LocalExecutor, run_tasks
from hilbench.experiments.matrix import CompareMatrix, cell_name, expand_matrix
from hilbench.experiments.pso import PsoSettings
from hilbench.experiments.sweep import expand_sweep, load_sweep
from hilbench.experiments.tasks import RunRecord, run_sim_task
from hilbench.experiments.tune import TuneSettings, run_tune

from .conftest import write_scenario

PLUGIN = "plugin:tests.plugins.faulty:faulty"
CONTROLLERS = f"pure-pursuit,example-pure-pursuit,{PLUGIN}"


def _key(recs: list[RunRecord]) -> list[tuple[int, int, dict[str, object]]]:
    return [
        (r.index, r.steps, {k: v for k, v in r.metrics.items() if k != "solver_ms"}) for r in recs
    ]


@pytest.fixture
def dask_client():  # type: ignore[no-untyped-def]
    distributed = pytest.importorskip("distributed")
    cluster = distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None
    )
    client = distributed.Client(cluster)
    yield client
    client.close()
    cluster.close()


@pytest.mark.slow
def test_compare_with_plugins_local_pool_and_dask(
    example_installed: Path, tmp_path: Path, dask_client: object
) -> None:
    scn = write_scenario(tmp_path, plugin=None, kind="mpc", duration=3.6, fast=True)
    m = CompareMatrix.from_options(
        controllers=CONTROLLERS, distributions="gaussian", peaks="3", seeds=2, base_seed=1
    )
    runs = expand_matrix(m, scn)
    assert [r.task.override_map()["controller.kind"] for r in runs[:3]] == [
        "pure-pursuit",
        "plugin",
        "plugin",
    ]
    tasks = [r.task for r in runs]
    with LocalExecutor(2) as ex:
        local = run_tasks(run_sim_task, tasks, ex)
    with DaskExecutor(client=dask_client) as ex:
        dask = run_tasks(run_sim_task, tasks, ex)
    assert _key(dask) == _key(local)
    errs = {r.metrics["tracking_error_m"]["mean"] for r in local}  # type: ignore[index]
    assert len(errs) >= 4  # the runs differ (else equality would prove nothing)
    by = {(r.controller, r.seed): rec.metrics for r, rec in zip(runs, local, strict=True)}
    for seed in (1, 2):
        builtin, example = by[("pure-pursuit", seed)], by[("example-pure-pursuit", seed)]
        # the example package re-implements the built-in: the same loop, to the bit
        assert example["tracking_error_m"] == builtin["tracking_error_m"]
        assert example["controller"] == "plugin:example-pure-pursuit"
        guard = by[(PLUGIN, seed)]["controller_guard"]
        assert isinstance(guard, dict) and guard["faults"]["raised"] == 0
    assert cell_name("gaussian", 3, PLUGIN) == "gaussian-p3-plugin-tests.plugins.faulty-faulty"


@pytest.mark.slow
def test_compare_cli_table_names_the_plugins(example_installed: Path, tmp_path: Path) -> None:
    scn = write_scenario(tmp_path, plugin=None, kind="mpc", duration=3.6, fast=True)
    out = tmp_path / "cmp"
    res = CliRunner().invoke(
        app,
        [
            "compare", str(scn), "--controllers", f"stanley,{CONTROLLERS}", "--distributions",
            "uniform", "--peaks", "2", "--seeds", "2", "--workers", "1", "--out", str(out),
            "--quiet", "--no-svg",
        ],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    doc = json.loads((out / "results.json").read_text(encoding="utf-8"))
    text = json.dumps(doc)
    assert "example-pure-pursuit" in text and PLUGIN in text
    assert (out / "runs" / "uniform-p2-plugin-tests.plugins.faulty-faulty").is_dir()


@pytest.mark.parametrize(
    ("item", "phrase"),
    [
        ("plugin:nope_mod:f", "cannot import 'nope_mod'"),
        ("not-a-controller", "expected items from mpc, ampc"),
    ],
)
def test_compare_refuses_a_plugin_it_cannot_load(item: str, phrase: str) -> None:
    with pytest.raises(ConfigError, match=phrase):
        CompareMatrix.from_options(
            controllers=f"mpc,{item}", distributions="gaussian", peaks="3", seeds=1, base_seed=1
        )


@pytest.mark.slow
def test_sweep_over_plugin_params_local_and_dask(tmp_path: Path, dask_client: object) -> None:
    write_scenario(tmp_path, params="{mode: none}", duration=3.6, fast=True)
    sw = tmp_path / "sw.yaml"
    sw.write_text(
        "scenario: scn.yaml\ngrid:\n  controller.params.mode: [none, raise, range]\n",
        encoding="utf-8",
    )
    runs = expand_sweep(load_sweep(sw), sw)
    tasks = [r.task for r in runs]
    with LocalExecutor(2) as ex:
        local = run_tasks(run_sim_task, tasks, ex)
    with DaskExecutor(client=dask_client) as ex:
        dask = run_tasks(run_sim_task, tasks, ex)
    assert _key(dask) == _key(local)
    faults = [r.metrics["controller_guard"]["faults"] for r in local]  # type: ignore[index]
    assert [f["raised"] for f in faults] == [0, 18, 0]  # steps 4, 9, ..., 89 of 90
    assert [f["out_of_range"] for f in faults] == [0, 0, 18]
    errs = [r.metrics["tracking_error_m"]["mean"] for r in local]  # type: ignore[index]
    assert len(set(errs)) == 3  # the runs differ (else equality would prove nothing)


@pytest.mark.slow
@pytest.mark.timeout(900)  # two executors, a Dask worker process to start
def test_tune_a_plugin_parameter_local_and_dask(tmp_path: Path, dask_client: object) -> None:
    scn = write_scenario(tmp_path, kind="stanley", plugin=None, duration=3.6, fast=True)
    settings = TuneSettings(
        scenario=str(scn), controller="plugin:stanley", seeds=1, base_seed=1,
        time_mode="none", params=(("k", 0.05, 4.0),),
    )  # fmt: skip
    pso = PsoSettings(particles=2, iterations=2, seed=0)
    with LocalExecutor(2) as ex:
        res = run_tune(settings, pso, executor=ex, run_fn=run_sim_task, checkpoint=tmp_path / "c")
    with DaskExecutor(client=dask_client) as ex:
        on_dask = run_tune(
            settings, pso, executor=ex, run_fn=run_sim_task, checkpoint=tmp_path / "d"
        )
    assert on_dask.best == res.best and on_dask.history == res.history
    assert set(res.best) == {"k"} and 0.05 <= res.best["k"] <= 4.0
    assert res.fitness <= 1.0  # the start (the default k = 1) has fitness 1
    with pytest.raises(ConfigError, match=r"'np' needs the Eq\. 8 horizon"):
        TuneSettings(scenario=str(scn), controller="stanley", params=(("k", 0.1, 2.0),))


@pytest.mark.slow
def test_tune_cli_with_param(tmp_path: Path) -> None:
    scn = write_scenario(tmp_path, kind="stanley", plugin=None, duration=3.6, fast=True)
    out = tmp_path / "tune"
    args = ["tune", str(scn), "--controller", "stanley", "-n", "1", "-p", "2", "--seeds", "1"]
    res = CliRunner().invoke(
        app, [*args, "--param", "k=0.2:3", "--workers", "1", "--out", str(out), "--quiet"]
    )
    assert res.exit_code == 0, res.output
    text = (out / "tuned.yaml").read_text(encoding="utf-8")
    assert "controller:\n  params:\n    k: " in text
    bad = CliRunner().invoke(app, [*args, "--param", "k=3", "--out", str(out), "--quiet"])
    assert bad.exit_code == 2 and "--param: expected NAME=LO:HI" in bad.output
