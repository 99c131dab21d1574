"""The same matrix gives the same results in-process, on a 2-worker pool and on Dask."""

from __future__ import annotations

from pathlib import Path

import pytest

from hilbench.errors import ConfigError
from hilbench.experiments.executors import (
    DaskExecutor,
    InProcessExecutor,
    LocalExecutor,
    make_executor,
    run_tasks,
)
from hilbench.experiments.matrix import CompareMatrix, expand_matrix
from hilbench.experiments.tasks import RunRecord, RunTask, run_function, run_sim_task
from hilbench.metrics import round_floats

from .conftest import strip_wall_clock


def _tasks(scenario: Path) -> list[RunTask]:
    m = CompareMatrix.from_options(
        controllers="mpc,um-ampc", distributions="gaussian", peaks="3", seeds=2, base_seed=5
    )
    return [r.task for r in expand_matrix(m, scenario)]


def _key(recs: list[RunRecord]) -> list[tuple[int, int, dict[str, object]]]:
    return [(r.index, r.steps, strip_wall_clock(r.metrics)) for r in recs]


@pytest.mark.slow
def test_results_identical_across_executors(fast_scenario: Path) -> None:
    distributed = pytest.importorskip("distributed")
    tasks = _tasks(fast_scenario)
    seen: list[int] = []
    with InProcessExecutor() as ex:
        one = run_tasks(run_sim_task, tasks, ex, on_record=lambda r: seen.append(r.index))
    assert sorted(seen) == [0, 1, 2, 3]
    # the runs differ from each other (else identity would prove nothing)
    errs = {r.metrics["tracking_error_m"]["mean"] for r in one}  # type: ignore[index]
    assert len(errs) == 4
    with LocalExecutor(2) as ex:
        two = run_tasks(run_sim_task, list(reversed(tasks)), ex)
    assert _key(two) == _key(one)
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None
    )
    client = distributed.Client(cluster)
    try:
        with DaskExecutor(client=client) as ex:
            dask = run_tasks(run_sim_task, tasks, ex)
    finally:
        client.close()
        cluster.close()
    assert _key(dask) == _key(one)
    # the wall-clock part is there (kept, just not compared)
    assert one[0].metrics["solver_ms"]["p50"] is not None  # type: ignore[index]


def test_make_executor_specs() -> None:
    assert isinstance(make_executor("local", 1), InProcessExecutor)
    ex = make_executor("local", 3)
    assert isinstance(ex, LocalExecutor) and ex.workers == 3
    ex.close()
    for bad in ("dask://nohost", "dask://:80", "ray://x:1", "local2"):
        with pytest.raises(ConfigError, match="--executor"):
            make_executor(bad, None)
    with pytest.raises(ConfigError, match="--workers"):
        make_executor("local", 0)


def test_duplicate_indices_rejected(fast_scenario: Path) -> None:
    t = RunTask(0, str(fast_scenario))
    with pytest.raises(ConfigError, match="unique"), InProcessExecutor() as ex:
        run_tasks(run_sim_task, [t, t], ex)


def test_bus_without_bench_is_a_clear_config_error(monkeypatch: pytest.MonkeyPatch) -> None:
    import hilbench.experiments.tasks as tasks

    monkeypatch.setattr(tasks, "bench_available", lambda: False)
    with pytest.raises(ConfigError, match="not available yet"):
        run_function("virtual")
    assert run_function(None) is run_sim_task


def test_horizon_stats_from_trace(fast_scenario: Path) -> None:
    t = RunTask(0, str(fast_scenario), overrides=(("controller.kind", "ampc"),), want_horizon=True)
    rec = run_sim_task(t)
    assert rec.out_dir is None
    assert 5 <= rec.horizon["np_mean"] <= rec.horizon["np_max"] <= 80
    assert rec.horizon["nc_mean"] > 0


def test_bench_run_function_matches_the_simulation(fast_scenario: Path) -> None:
    import hilbench.experiments.tasks as tasks

    if not tasks.bench_available():
        pytest.skip("hilbench.nodes.run_bench not available")
    assert run_function("virtual") is tasks.run_bench_task
    t = RunTask(0, str(fast_scenario), overrides=(("duration_s", 1.0),), bus="virtual")
    bench, sim = tasks.run_bench_task(t), run_sim_task(t)
    assert bench.steps == sim.steps == 25
    # as written to metrics.json: 10 significant digits (the bench's stamps differ in the
    # last bits of a float)
    for key in ("tracking_error_m", "delay_s", "effective_delay_s", "overwritten_commands"):
        assert round_floats(bench.metrics[key]) == round_floats(sim.metrics[key])
