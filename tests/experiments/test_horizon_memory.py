"""tune's ``--time np`` reads a run's horizons from memory (issue 29: no trace written for an
evaluation that needs only its metrics): the same numbers as the trace's columns."""

from __future__ import annotations

import tempfile
from pathlib import Path

import pytest

from hilbench.experiments.tasks import RunTask, horizon_stats, run_sim_task
from tests.helpers import PAPER

OVERRIDES = (
    ("controller.kind", "um-ampc"),
    ("controller.horizon.scaling", "paper"),
    ("duration_s", 2.0),
)


def test_memory_and_trace_give_the_same_horizons(tmp_path: Path) -> None:
    out = tmp_path / "run"
    written = run_sim_task(
        RunTask(0, str(PAPER), OVERRIDES, out_dir=str(out), include_timing=False, want_horizon=True)
    )
    assert written.horizon == horizon_stats(out / "trace.csv")
    assert written.horizon["np_max"] > 0 and written.horizon["np_mean"] > 0


def test_an_evaluation_writes_no_file(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    def refuse(*_a: object, **_k: object) -> None:
        raise AssertionError("a tune evaluation made a temporary directory")

    monkeypatch.setattr(tempfile, "TemporaryDirectory", refuse)
    monkeypatch.chdir(tmp_path)
    rec = run_sim_task(RunTask(0, str(PAPER), OVERRIDES, include_timing=False, want_horizon=True))
    ref = run_sim_task(
        RunTask(
            0,
            str(PAPER),
            OVERRIDES,
            out_dir=str(tmp_path / "ref"),
            include_timing=False,
            want_horizon=True,
        )
    )
    assert rec.horizon == ref.horizon and rec.metrics == ref.metrics
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ref"]


def test_no_horizon_asked_none_given() -> None:
    rec = run_sim_task(RunTask(0, str(PAPER), OVERRIDES, include_timing=False))
    assert rec.horizon == {}
