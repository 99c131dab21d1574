"""RunMetrics: the one model of metrics.json; absent sections stay absent, nulls stay null."""

from __future__ import annotations

from pathlib import Path

import pytest
from pydantic import ValidationError

from hilbench.metrics import RunMetrics, build_run_metrics, metrics_json
from hilbench.scenario import load_scenario
from hilbench.sim.runner import simulate

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def sim_metrics() -> dict[str, object]:
    scn = load_scenario(ROOT / "scenarios" / "paper-dlc-120.yaml", overrides={"duration_s": 1.0})
    return simulate(scn, include_timing=False).metrics


def test_sim_shape_round_trips(sim_metrics: dict[str, object]) -> None:
    m = RunMetrics.model_validate(sim_metrics)
    assert m.as_dict() == sim_metrics
    assert metrics_json(m.as_dict()) == metrics_json(sim_metrics)
    assert m.relaxations is not None and m.complete is True
    assert m.bus is None and "bus" not in sim_metrics and "tau_recovery" not in sim_metrics
    assert sim_metrics["solver_ms"] == {"mean": None, "p50": None, "p99": None, "max": None}


def test_builder_adds_only_given_sections(sim_metrics: dict[str, object]) -> None:
    base = {k: v for k, v in sim_metrics.items() if k not in {"relaxations", "complete"}}
    faults = base.pop("faults")
    assert isinstance(faults, dict)
    m = build_run_metrics(
        base,
        faults=faults,
        controller="external",
        tau_recovery={"commands": 0, "max_abs_error_s": None},
    )
    d = m.as_dict()
    assert d["controller"] == "external"
    assert d["tau_recovery"] == {"commands": 0, "max_abs_error_s": None}
    assert not {"complete", "failure", "relaxations", "bus", "realtime"} & set(d)


def test_unknown_keys_are_refused(sim_metrics: dict[str, object]) -> None:
    with pytest.raises(ValidationError):
        RunMetrics.model_validate({**sim_metrics, "surprise": 1})
