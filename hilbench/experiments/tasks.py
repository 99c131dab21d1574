"""One run of an experiment: the task sent to a worker, the record it sends back.

A task names a scenario file and dotted overrides (``{"controller.kind": "ampc", "seed": 3}``);
the worker loads and validates the scenario itself, so a task is a few hundred bytes of plain
data that pickles to any executor (a local process pool or a Dask cluster). Each run is seeded
by its own scenario (``seed``), so a task's result does not depend on where or when it runs.

The run function is swappable: :func:`run_sim_task` runs the in-process simulation
(:func:`hilbench.sim.runner.simulate`); :func:`run_bench_task` runs the bench on a CAN bus
through ``hilbench.nodes.run_bench`` once that exists. :func:`run_function` picks one.
"""

from __future__ import annotations

import contextlib
import csv
import tempfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from hilbench.control.plugin import PluginExitError
from hilbench.delay import make_sampler
from hilbench.errors import ConfigError
from hilbench.metrics.horizon import horizon_summary
from hilbench.plant import PlantError
from hilbench.scenario import Scenario, load_scenario

__all__ = [
    "RUN_FAILURES",
    "RunFunction",
    "RunRecord",
    "RunTask",
    "bench_available",
    "horizon_stats",
    "load_task_scenario",
    "run_bench_task",
    "run_function",
    "run_sim_task",
    "validate_task",
]

Override = tuple[str, object]

#: The failures that end one run with a partial run directory (``"complete": false``).
RUN_FAILURES = (PluginExitError, PlantError)


@dataclass(frozen=True)
class RunTask:
    """What a worker needs for one run.

    ``overrides`` are applied by :func:`hilbench.scenario.load_scenario`; ``out_dir`` (when
    given) receives the run directory (metrics.json, trace.csv, scenario.yaml);
    ``want_horizon`` asks for the mean and max prediction horizon of the run (read from the
    trace, which is then written to a temporary directory if ``out_dir`` is None);
    ``failed_dir`` (when given) receives the partial run directory of a run that fails
    (a plugin that exits, a plant that fails mid-run: ``"complete": false``).
    """

    index: int
    scenario_path: str
    overrides: tuple[Override, ...] = ()
    out_dir: str | None = None
    include_timing: bool = True
    want_horizon: bool = False
    bus: str | None = None
    failed_dir: str | None = None

    def override_map(self) -> dict[str, object]:
        return dict(self.overrides)


@dataclass(frozen=True)
class RunRecord:
    """What a worker returns: the run's metrics (``metrics.json`` content) and a few extras.

    ``horizon`` holds ``np_mean``, ``np_max``, ``nc_mean`` (prediction / control horizon in
    steps, over the run's periods) when the task asked for it.
    """

    index: int
    metrics: dict[str, object]
    steps: int
    out_dir: str | None = None
    horizon: dict[str, float] = field(default_factory=dict)


RunFunction = Callable[[RunTask], RunRecord]


def load_task_scenario(task: RunTask) -> Scenario:
    """The task's scenario with its overrides applied (validated; ScenarioError if not)."""
    return load_scenario(Path(task.scenario_path), overrides=task.override_map())


def validate_task(task: RunTask) -> Scenario:
    """Load the task's scenario and build its delay sampler, so bad input fails before any run.

    The sampler check catches parameters the overridden ``delay.kind`` does not use (e.g. a
    base scenario with ``mean_s`` run with ``delay.kind: uniform``).
    """
    scn = load_task_scenario(task)
    make_sampler(scn.delay, ts=scn.ts_s, base_dir=Path(task.scenario_path).parent)
    return scn


def horizon_stats(trace_csv: Path) -> dict[str, float]:
    """Mean and max of the ``np`` column and mean of ``nc`` of a trace.csv (steps)."""
    nps: list[float] = []
    ncs: list[float] = []
    with trace_csv.open(encoding="utf-8", newline="") as fh:
        for row in csv.DictReader(fh):
            if row.get("np"):
                nps.append(float(row["np"]))
            if row.get("nc"):
                ncs.append(float(row["nc"]))
    return horizon_summary(nps, ncs)


Runner = Callable[
    [Scenario, Path, Path | None, bool, bool], tuple[Mapping[str, object], int, dict[str, float]]
]
"""(scenario, base dir, run directory or None, include timing, want horizon) -> (metrics,
steps, horizon stats: empty unless wanted)."""


def _run_with(task: RunTask, runner: Runner) -> RunRecord:
    """``_run_once``; a run that fails (RUN_FAILURES) leaves its partial run directory in
    ``task.failed_dir``: moved there from ``out_dir``, or run again into it (the run is
    deterministic: it fails the same way), then the failure is raised."""
    try:
        return _run_once(task, runner)
    except RUN_FAILURES:
        if task.failed_dir is None:
            raise
        failed = Path(task.failed_dir)
        failed.parent.mkdir(parents=True, exist_ok=True)
        if task.out_dir is not None and (Path(task.out_dir) / "metrics.json").exists():
            Path(task.out_dir).rename(failed)
            raise
        scn = load_task_scenario(task)
        runner(scn, Path(task.scenario_path).parent, failed, task.include_timing, False)
        raise


def _run_once(task: RunTask, runner: Runner) -> RunRecord:
    scn = load_task_scenario(task)
    base = Path(task.scenario_path).parent
    out = None if task.out_dir is None else Path(task.out_dir)
    metrics, steps, hz = runner(scn, base, out, task.include_timing, task.want_horizon)
    return RunRecord(task.index, dict(metrics), steps, task.out_dir, hz)


def _sim(
    scn: Scenario, base: Path, out: Path | None, timing: bool, want_horizon: bool
) -> tuple[Mapping[str, object], int, dict[str, float]]:
    """The in-process run; its horizon stats come from memory (no trace is written for a
    task without a run directory: a tune evaluation writes nothing)."""
    from hilbench.sim.runner import simulate

    res = simulate(scn, base_dir=base, out_dir=out, include_timing=timing)
    return res.metrics, res.steps, (dict(res.horizon) if want_horizon else {})


def run_sim_task(task: RunTask) -> RunRecord:
    """Run one task with the deterministic in-process simulation (no bus)."""
    return _run_with(task, _sim)


def bench_available() -> bool:
    """True when ``hilbench.nodes`` provides ``run_bench`` (the three nodes on a CAN bus)."""
    from hilbench import nodes

    return callable(getattr(nodes, "run_bench", None))


def run_bench_task(task: RunTask) -> RunRecord:
    """Run one task on the bench: ``hilbench.nodes.run_bench`` with ``interface=task.bus``
    (the three nodes on a CAN bus; lockstep gives the in-process simulation's results).

    ``run_bench`` always writes a run directory; without ``task.out_dir`` it goes to a
    temporary directory that is removed afterwards.
    """
    from hilbench import nodes

    run_bench = getattr(nodes, "run_bench", None)
    if not callable(run_bench):
        raise ConfigError("the bench runner hilbench.nodes.run_bench is not available yet")
    iface = task.bus or "auto"

    def bench(
        scn: Scenario, base: Path, out: Path | None, timing: bool, want_horizon: bool
    ) -> tuple[Mapping[str, object], int, dict[str, float]]:
        with contextlib.ExitStack() as stack:
            if out is None:
                out = Path(
                    stack.enter_context(tempfile.TemporaryDirectory(prefix="hilbench-bench-"))
                )
            res = run_bench(scn, out_dir=out, base_dir=base, interface=iface, include_timing=timing)
            hz = horizon_stats(out / "trace.csv") if want_horizon else {}
        metrics: Mapping[str, object] = res.metrics
        samples = metrics.get("samples")
        return metrics, samples if isinstance(samples, int) else 0, hz

    return _run_with(task, bench)


def run_function(bus: str | None) -> RunFunction:
    """The run function for ``--bus``: None runs in-process; a bus name needs ``run_bench``."""
    if bus is None:
        return run_sim_task
    if not bench_available():
        raise ConfigError(
            f"--bus {bus}: running the bench on a CAN bus is not available yet "
            "(hilbench.nodes.run_bench is missing); leave out --bus to use the in-process "
            "simulation, which gives the same results in lockstep mode"
        )
    return run_bench_task
