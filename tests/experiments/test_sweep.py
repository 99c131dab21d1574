"""Sweep files: validation with clear errors, grid / zip / link / random expansion."""

from __future__ import annotations

from pathlib import Path

import pytest

from hilbench.errors import ScenarioError
from hilbench.experiments.sweep import expand_sweep, load_sweep
from tests.helpers import SCENARIOS

SWEEPS = SCENARIOS / "sweeps"


def _write(tmp: Path, text: str, scenario: Path) -> Path:
    p = tmp / "sw.yaml"
    p.write_text(f"scenario: {scenario.name}\n" + text, encoding="utf-8")
    return p


def test_shipped_horizon_sweep_links_nc_to_np() -> None:
    path = SWEEPS / "horizon.yaml"
    runs = expand_sweep(load_sweep(path), path)
    nps = [r.params["controller.np"] for r in runs]
    ncs = [r.params["controller.nc"] for r in runs]
    assert nps == [10, 20, 30, 40, 50, 60, 70, 80]
    # Eq. 7's Nc = round(Np / 4), Python's half-to-even rounding
    assert ncs == [2, 5, 8, 10, 12, 15, 18, 20]
    assert all(isinstance(n, int) for n in ncs)
    assert runs[0].task.override_map()["controller.kind"] == "mpc"


def test_shipped_speed_sweep_has_replicates() -> None:
    path = SWEEPS / "speed.yaml"
    runs = expand_sweep(load_sweep(path), path)
    assert len(runs) == 4 * 3 * 2
    assert [r.seed for r in runs[:2]] == [1, 2]  # scenario seed + replicate
    assert runs[1].task.override_map()["seed"] == 2


def test_zip_and_grid_product(fast_scenario: Path, tmp_path: Path) -> None:
    p = _write(
        tmp_path,
        "grid:\n  controller.kind: [mpc, ampc]\nzip:\n  speed_kmh: [60.0, 120.0]\n"
        "  delay.peak_ts: [1, 3]\n",
        fast_scenario,
    )
    runs = expand_sweep(load_sweep(p), p)
    got = [
        (r.params["controller.kind"], r.params["speed_kmh"], r.params["delay.peak_ts"])
        for r in runs
    ]
    assert got == [("mpc", 60.0, 1), ("mpc", 120.0, 3), ("ampc", 60.0, 1), ("ampc", 120.0, 3)]


def test_random_sweep_is_seeded(fast_scenario: Path, tmp_path: Path) -> None:
    p = _write(
        tmp_path,
        "random:\n  speed_kmh: {low: 60, high: 120}\n"
        "  controller.np: {low: 10, high: 30, integer: true}\n"
        "samples: 5\nseed: 7\n",
        fast_scenario,
    )
    a = [r.params for r in expand_sweep(load_sweep(p), p)]
    b = [r.params for r in expand_sweep(load_sweep(p), p)]
    assert a == b and len(a) == 5
    assert all(60 <= x["speed_kmh"] <= 120 for x in a)  # type: ignore[operator]
    nps = [x["controller.np"] for x in a]
    assert all(isinstance(n, int) and 10 <= n <= 30 for n in nps)
    assert len({x["speed_kmh"] for x in a}) == 5


@pytest.mark.parametrize(
    ("body", "field", "expected"),
    [
        ("grid:\n  controller.np: []\n", "grid.controller.np", "at least 1"),
        ("grid: {}\n", "<top-level>", "at least one of grid"),
        (
            "grid:\n  controller.np: [10]\nrandom:\n  speed_kmh: {low: 1, high: 2}\nsamples: 2\n",
            "<top-level>",
            "not both",
        ),
        ("random:\n  speed_kmh: {low: 1, high: 2}\n", "<top-level>", "random needs samples"),
        (
            "random:\n  speed_kmh: {low: 3, high: 2}\nsamples: 2\n",
            "random.speed_kmh",
            "low must be below high",
        ),
        ("zip:\n  speed_kmh: [60.0]\n  delay.peak_ts: [1, 2]\n", "<top-level>", "same length"),
        (
            "grid:\n  controller.np: [10]\nlink:\n  controller.nc: {from: controller.nq}\n",
            "<top-level>",
            "neither swept",
        ),
        ("grid:\n  controller.np: [10]\nbogus: 1\n", "bogus", "extra"),
    ],
)
def test_sweep_file_errors_name_the_field(
    fast_scenario: Path, tmp_path: Path, body: str, field: str, expected: str
) -> None:
    p = _write(tmp_path, body, fast_scenario)
    with pytest.raises(ScenarioError) as ei:
        load_sweep(p)
    assert ei.value.file == str(p)
    assert ei.value.field == field
    assert expected.lower() in ei.value.expected.lower()


def test_bad_dotted_path_fails_before_any_run(fast_scenario: Path, tmp_path: Path) -> None:
    p = _write(tmp_path, "grid:\n  controller.npp: [10, 20]\n", fast_scenario)
    with pytest.raises(ScenarioError) as ei:
        expand_sweep(load_sweep(p), p)
    assert ei.value.file == str(p)
    assert ei.value.field == "controller.npp"
    assert "did you mean 'np'" in ei.value.expected


def test_bad_value_names_the_run(fast_scenario: Path, tmp_path: Path) -> None:
    p = _write(tmp_path, "grid:\n  controller.np: [10, -1]\n", fast_scenario)
    with pytest.raises(ScenarioError, match=r"run 1: \{'controller.np': -1\}"):
        expand_sweep(load_sweep(p), p)


def test_missing_scenario(tmp_path: Path) -> None:
    p = tmp_path / "sw.yaml"
    p.write_text("scenario: nope.yaml\ngrid:\n  seed: [1]\n", encoding="utf-8")
    with pytest.raises(ScenarioError) as ei:
        expand_sweep(load_sweep(p), p)
    assert ei.value.field == "scenario"
