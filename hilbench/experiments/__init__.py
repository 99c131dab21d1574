"""hilbench.experiments: comparison matrices, sweeps, PSO tuning and their executors.

See docs/experiments.md. Library code only: the CLI (``hilbench compare|sweep|tune``) prints.
"""

from hilbench.experiments.compare import CompareResult, plan_compare, run_compare
from hilbench.experiments.executors import (
    DaskExecutor,
    Executor,
    InProcessExecutor,
    LocalExecutor,
    make_executor,
    run_tasks,
)
from hilbench.experiments.matrix import CompareMatrix, MatrixRun, cell_name, expand_matrix
from hilbench.experiments.pso import PsoSettings, PsoState, init_swarm, pso_step
from hilbench.experiments.results import key_metrics, load_results, markdown_table
from hilbench.experiments.stats import Interval, aggregate, paired_percent, t_interval
from hilbench.experiments.sweep import SweepFile, SweepResult, expand_sweep, load_sweep, run_sweep
from hilbench.experiments.tasks import (
    RunFunction,
    RunRecord,
    RunTask,
    run_bench_task,
    run_function,
    run_sim_task,
)
from hilbench.experiments.tune import PAPER_PSO, TuneResult, TuneSettings, run_tune, tuned_yaml

__all__ = [
    "PAPER_PSO",
    "CompareMatrix",
    "CompareResult",
    "DaskExecutor",
    "Executor",
    "InProcessExecutor",
    "Interval",
    "LocalExecutor",
    "MatrixRun",
    "PsoSettings",
    "PsoState",
    "RunFunction",
    "RunRecord",
    "RunTask",
    "SweepFile",
    "SweepResult",
    "TuneResult",
    "TuneSettings",
    "aggregate",
    "cell_name",
    "expand_matrix",
    "expand_sweep",
    "init_swarm",
    "key_metrics",
    "load_results",
    "load_sweep",
    "make_executor",
    "markdown_table",
    "paired_percent",
    "plan_compare",
    "pso_step",
    "run_bench_task",
    "run_compare",
    "run_function",
    "run_sim_task",
    "run_sweep",
    "run_tasks",
    "run_tune",
    "t_interval",
    "tuned_yaml",
]
