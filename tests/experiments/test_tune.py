"""hilbench tune, small: it finishes, improves on its first iteration, resumes identically."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from hilbench.errors import ConfigError
from hilbench.experiments.executors import InProcessExecutor
from hilbench.experiments.pso import PsoSettings
from hilbench.experiments.tasks import run_sim_task
from hilbench.experiments.tune import COEFFS, TuneSettings, run_tune, tuned_yaml
from hilbench.scenario import load_scenario
from tests.helpers import write_fast


@pytest.fixture(scope="module")
def scenario(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_fast(tmp_path_factory.mktemp("tune"), duration=3.4)


def _settings(scenario: Path) -> TuneSettings:
    # Ts 40 ms, peak 3 Ts: Table 4's coefficients give Np up to ~39 here, so the budget is
    # raised above the default 30 (which is sized for the paper's Ts 20 ms).
    return TuneSettings(
        scenario=str(scenario), controller="ampc", seeds=1, base_seed=3, np_budget=60
    )


# 4 particles x 3 iterations is a tiny swarm: with this swarm seed it finds better points in
# iterations 2 and 3 (seeds 0 and 1 do not within 3 iterations; the test is deterministic).
PSO = PsoSettings(particles=4, iterations=3, seed=3)


@pytest.mark.slow
def test_tune_improves_and_resumes_identically(scenario: Path, tmp_path: Path) -> None:
    with InProcessExecutor() as ex:
        full = run_tune(
            _settings(scenario),
            PSO,
            executor=ex,
            run_fn=run_sim_task,
            checkpoint=tmp_path / "full.json",
        )
        assert len(full.history) == 3
        first = full.history[0]["best"]
        assert full.fitness < first  # type: ignore[operator]
        assert full.fitness < 1.0  # better than the scenario's own (Table 4) coefficients
        ck = tmp_path / "part.json"
        short = PsoSettings(particles=4, iterations=2, seed=3)
        run_tune(_settings(scenario), short, executor=ex, run_fn=run_sim_task, checkpoint=ck)
        resumed = run_tune(
            _settings(scenario), PSO, executor=ex, run_fn=run_sim_task, checkpoint=ck, resume=True
        )
    assert resumed.best == full.best
    assert resumed.fitness == full.fitness
    assert resumed.history == full.history
    assert resumed.reference == full.reference
    # the tuned block loads into a scenario
    text = tuned_yaml(full.best, fitness=full.fitness, scenario=str(scenario), note="test")
    block = yaml.safe_load(text)
    assert set(block["controller"]["horizon"]) == set(COEFFS)
    over = {f"controller.horizon.{k}": v for k, v in block["controller"]["horizon"].items()}
    scn = load_scenario(scenario, overrides=over)
    assert scn.controller.horizon.k1 == full.best["k1"]


def test_resume_refuses_another_problem(scenario: Path, tmp_path: Path) -> None:
    ck = tmp_path / "ck.json"
    one = PsoSettings(particles=2, iterations=1, seed=1)
    with InProcessExecutor() as ex:
        run_tune(_settings(scenario), one, executor=ex, run_fn=run_sim_task, checkpoint=ck)
        other = PsoSettings(particles=3, iterations=2, seed=1)
        with pytest.raises(ConfigError, match="another problem"):
            run_tune(
                _settings(scenario),
                other,
                executor=ex,
                run_fn=run_sim_task,
                checkpoint=ck,
                resume=True,
            )


def test_fixed_horizon_controller_is_refused(scenario: Path) -> None:
    with pytest.raises(ConfigError, match="ampc"):
        TuneSettings(scenario=str(scenario), controller="mpc")
