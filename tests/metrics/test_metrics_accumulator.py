"""MetricsAccumulator on synthetic data: known errors, sections, steering, JSON stability."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from hilbench.errors import ConfigError
from hilbench.metrics import (
    MetricsAccumulator,
    SteadyStateModel,
    metrics_json,
    round_floats,
    write_metrics_json,
)
from hilbench.track.base import FloatArray, Section
from hilbench.vehicle.state import VehicleState

Y_REF = 0.5


@dataclass
class StubTrack:
    """y_ref = 0.5 m everywhere; sections A [0, 10), B [10, 20), C [20, 30) m."""

    name: str = "stub"
    x_start: float = -10.0
    x_end: float = 40.0
    sections: tuple[Section, ...] = (
        Section("A", 0, 10),
        Section("B", 10, 20),
        Section("C", 20, 30),
    )

    def y(self, x: FloatArray | float) -> FloatArray:
        return np.full_like(np.asarray(x, dtype=np.float64), Y_REF)

    def heading(self, x: FloatArray | float) -> FloatArray:
        return np.zeros_like(np.asarray(x, dtype=np.float64))

    def curvature(self, x: FloatArray | float) -> FloatArray:
        return np.zeros_like(np.asarray(x, dtype=np.float64))


class StubModel:
    """w_ref = 2 delta, beta_ref = 0.5 delta (numbers chosen to make the errors obvious)."""

    def steady_yaw_rate(self, vx: float, delta: float) -> float:
        return 2.0 * delta

    def steady_sideslip(self, vx: float, delta: float) -> float:
        return 0.5 * delta


VX = 20.0
DELTA = 0.1  # w_ref = 0.2, beta_ref = 0.05


def _state(x: float, e_y: float, e_w: float, e_b: float) -> VehicleState:
    """A state whose three errors are exactly (e_y, e_w, e_b)."""
    beta = 0.5 * DELTA - e_b
    return VehicleState(
        t=0.0,
        x=x,
        y=Y_REF - e_y,
        psi=0.0,
        vx=VX,
        vy=VX * math.tan(beta),
        r=2.0 * DELTA - e_w,
        delta=DELTA,
    )


# (x, e_y, e_w, e_b, command)
ROWS = [
    (-5.0, 9.0, 0.0, 0.0, 0.0),  # lead-in: overall only
    (1.0, 0.3, 0.01, 0.001, 0.1),
    (5.0, -0.4, -0.02, 0.002, 0.3),
    (12.0, 1.0, 0.03, -0.003, 0.2),
    (15.0, -1.0, 0.0, 0.0, 0.2),
    (25.0, 0.0, 0.05, 0.01, -0.1),
]


def _fill(acc: MetricsAccumulator) -> None:
    for x, e_y, e_w, e_b, u in ROWS:
        acc.add_sample(_state(x, e_y, e_w, e_b), u)
    for d in (0.01, 0.02, 0.03, 0.04, 0.05):
        acc.add_delay(d)
        acc.add_effective_delay(d + 0.02)
    acc.add_overwritten(2)
    acc.add_overwritten(1)
    acc.add_solver(0.004, False)
    acc.add_solver(None, True)
    acc.add_solver(0.006, False)
    acc.add_deadline_miss()


def _stats(v: list[float]) -> dict[str, float]:
    a = np.asarray(v)
    return {
        "mean": float(np.mean(np.abs(a))),
        "peak": float(np.max(np.abs(a))),
        "rms": float(np.sqrt(np.mean(a * a))),
        "signed_mean": float(np.mean(a)),
    }


def _approx(got: object, want: dict[str, float]) -> None:
    assert isinstance(got, dict)
    for k, v in want.items():
        assert got[k] == pytest.approx(v, rel=1e-12, abs=1e-15), k


@pytest.fixture
def result() -> dict[str, object]:
    acc = MetricsAccumulator(StubTrack(), StubModel(), ts=0.02)
    _fill(acc)
    return acc.result(controller="mpc", seed=3)


def test_stub_satisfies_protocol() -> None:
    assert isinstance(StubModel(), SteadyStateModel)


def test_overall_errors(result: dict[str, object]) -> None:
    _approx(result["tracking_error_m"], _stats([r[1] for r in ROWS]))
    _approx(result["yaw_rate_error_rad_s"], _stats([r[2] for r in ROWS]))
    _approx(result["sideslip_error_rad"], _stats([r[3] for r in ROWS]))
    assert result["samples"] == len(ROWS)
    assert (result["controller"], result["seed"], result["ts_s"]) == ("mpc", 3, 0.02)


def test_per_section_attribution(result: dict[str, object]) -> None:
    sections = result["sections"]
    assert isinstance(sections, dict) and list(sections) == ["A", "B", "C"]
    _approx(sections["A"], _stats([0.3, -0.4]))
    _approx(sections["B"], _stats([1.0, -1.0]))
    _approx(sections["C"], _stats([0.0]))
    assert [sections[n]["samples"] for n in "ABC"] == [2, 2, 1]
    assert sections["A"]["yaw_rate_mean"] == pytest.approx(0.015)
    assert sections["B"]["yaw_rate_peak"] == pytest.approx(0.03)
    assert sections["C"]["sideslip_mean"] == pytest.approx(0.01)
    # the steering increment of a sample belongs to that sample's section
    assert sections["A"]["du_peak"] == pytest.approx(0.2)  # 0.1 - 0.0, 0.3 - 0.1
    assert sections["C"]["du_peak"] == pytest.approx(0.3)  # -0.1 - 0.2


def test_steering_fluctuation(result: dict[str, object]) -> None:
    u = np.array([r[4] for r in ROWS])
    du, d2u = np.diff(u), np.diff(u, 2)
    _approx(
        result["steering"],
        {
            "du_rms": float(np.sqrt(np.mean(du**2))),
            "du_peak": float(np.max(np.abs(du))),
            "d2u_rms": float(np.sqrt(np.mean(d2u**2))),
        },
    )


def test_delays_and_counters(result: dict[str, object]) -> None:
    delay, eff = result["delay_s"], result["effective_delay_s"]
    assert isinstance(delay, dict) and isinstance(eff, dict)
    assert delay["max"] == 0.05 and delay["mean"] == pytest.approx(0.03)
    assert delay["p50"] == pytest.approx(0.03, rel=1e-3) and delay["p99"] == pytest.approx(
        0.04, rel=1e-3
    )  # 'lower' order statistic of 5 values
    assert eff["max"] == pytest.approx(0.07) and eff["p50"] == pytest.approx(0.05, rel=1e-3)
    solver = result["solver_ms"]
    assert isinstance(solver, dict)
    assert solver["max"] == pytest.approx(6.0) and solver["p50"] == pytest.approx(4.0, rel=1e-3)
    assert result["solver_calls"] == 3 and result["solver_failures"] == 1
    assert result["overwritten_commands"] == 3 and result["deadline_misses"] == 1


REQUIRED_KEYS = [
    "tracking_error_m.mean",
    "tracking_error_m.peak",
    "tracking_error_m.rms",
    "tracking_error_m.signed_mean",
    "yaw_rate_error_rad_s.mean",
    "yaw_rate_error_rad_s.peak",
    "yaw_rate_error_rad_s.rms",
    "sideslip_error_rad.mean",
    "sideslip_error_rad.peak",
    "sideslip_error_rad.rms",
    "delay_s.mean",
    "delay_s.p50",
    "delay_s.p99",
    "delay_s.max",
    "effective_delay_s.mean",
    "effective_delay_s.p50",
    "effective_delay_s.p99",
    "effective_delay_s.max",
    "solver_ms.p50",
    "solver_ms.p99",
    "solver_ms.max",
    "solver_failures",
    "overwritten_commands",
    "deadline_misses",
    "steering.du_rms",
    "steering.du_peak",
    "steering.d2u_rms",
    "sections",
    "samples",
    "controller",
    "seed",
]


def test_required_keys(result: dict[str, object]) -> None:
    for dotted in REQUIRED_KEYS:
        node: object = result
        for part in dotted.split("."):
            assert isinstance(node, dict) and part in node, dotted
            node = node[part]


def test_reproducible_mode_has_no_timing() -> None:
    acc = MetricsAccumulator(StubTrack(), StubModel(), ts=0.02)
    _fill(acc)
    res = acc.result(controller="mpc", seed=3, include_timing=False)
    assert res["solver_ms"] == {"mean": None, "p50": None, "p99": None, "max": None}
    assert res["solver_calls"] == 3 and res["solver_failures"] == 1


def test_empty_and_nonfinite() -> None:
    acc = MetricsAccumulator(StubTrack(), StubModel(), ts=0.02)
    res = acc.result(controller="mpc", seed=0)
    assert res["tracking_error_m"] == {"mean": None, "peak": None, "rms": None, "signed_mean": None}
    assert json.loads(metrics_json(res))["delay_s"]["p50"] is None
    acc.add_sample(_state(1.0, 0.1, 0.0, 0.0), 0.0)
    acc.add_sample(_state(2.0, math.nan, 0.0, 0.0), 0.5)  # diverged plant: skipped, counted
    acc.add_sample(_state(3.0, 0.3, 0.0, 0.0), 0.1)
    res = acc.result(controller="mpc", seed=0)
    assert res["samples"] == 3 and res["nonfinite_samples"] == 1
    _approx(res["tracking_error_m"], _stats([0.1, 0.3]))
    assert res["steering"] == {"du_rms": None, "du_peak": None, "d2u_rms": None}


def test_invalid_arguments() -> None:
    with pytest.raises(ConfigError):
        MetricsAccumulator(StubTrack(), StubModel(), ts=0.0)
    dup = StubTrack(sections=(Section("A", 0, 1), Section("A", 1, 2)))
    with pytest.raises(ConfigError):
        MetricsAccumulator(dup, StubModel(), ts=0.02)
    acc = MetricsAccumulator(StubTrack(), StubModel(), ts=0.02)
    with pytest.raises(ConfigError):
        acc.add_overwritten(-1)


def test_json_is_byte_identical(tmp_path: Path) -> None:
    paths = []
    for i in range(2):
        acc = MetricsAccumulator(StubTrack(), StubModel(), ts=0.02)
        _fill(acc)
        paths.append(tmp_path / f"m{i}.json")
        write_metrics_json(paths[-1], acc.result(controller="mpc", seed=3, include_timing=False))
    a, b = (p.read_bytes() for p in paths)
    assert a == b and a.endswith(b"}\n") and not a.endswith(b"\n\n")
    data = json.loads(a)
    assert list(data) == sorted(data)
    assert a.decode().startswith('{\n  "controller": "mpc",')
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m0.json", "m1.json"]  # no temps


def test_rounding() -> None:
    assert round_floats(0.1 + 0.2) == 0.3
    assert round_floats({"a": [1.23456789012345, -0.0, math.inf], "b": True, "c": 7}) == {
        "a": [1.23456789, 0.0, None],
        "b": True,
        "c": 7,
    }
    assert json.dumps(round_floats(1 / 3)) == "0.3333333333"
