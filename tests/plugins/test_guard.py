"""Containment in the simulation: a plugin that raises, returns NaN/inf, an out-of-range
angle, or is too slow is counted by kind, replaced by the documented safe output, and the
run and its log stay whole."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import pytest

from hilbench.scenario import load_scenario
from hilbench.sim.runner import simulate

from .conftest import write_scenario

EVERY = 5
U_MAX = math.radians(10.0)  # controller.u_max_deg default
KINDS = {
    "raise": "raised",
    "nan": "non_finite",
    "inf": "non_finite",
    "range": "out_of_range",
    "slow": "overrun",
}


def _trace(out: Path) -> list[dict[str, str]]:
    with (out / "trace.csv").open(encoding="utf-8") as f:
        return list(csv.DictReader(f))


@pytest.mark.parametrize("mode", list(KINDS))
def test_each_fault_is_contained(tmp_path: Path, mode: str) -> None:
    path = write_scenario(tmp_path, params=f"{{mode: {mode}, every: {EVERY}}}", duration=3.0)
    scn = load_scenario(path)
    res = simulate(scn, out_dir=tmp_path / "run")
    m = res.metrics
    faulted = [k for k in range(res.steps) if k % EVERY == EVERY - 1]
    assert res.steps == 75 and len(faulted) == 15
    guard = m["controller_guard"]
    assert isinstance(guard, dict)
    counts = guard["faults"]
    kind = KINDS[mode]
    if kind == "overrun":  # at least the slow steps (a loaded host may add some)
        assert counts[kind] >= len(faulted)
    else:
        assert counts[kind] == len(faulted)
    assert all(v == 0 for k, v in counts.items() if k != kind)
    assert guard["replaced"] == sum(counts.values()) == m["solver_failures"]
    assert guard["first_error"].startswith(f"step {EVERY - 1}: ")
    rows = _trace(tmp_path / "run")
    assert [int(r["k"]) for r in rows] == list(range(res.steps))  # nothing lost
    cmds = [float(r["cmd"]) for r in rows]
    assert all(math.isfinite(c) and abs(c) <= U_MAX + 1e-9 for c in cmds)  # trace: 10 digits
    for k in faulted:
        if kind == "out_of_range":
            assert cmds[k] == pytest.approx(U_MAX, abs=1e-9)  # clipped
        else:
            assert cmds[k] == cmds[k - 1]  # the last valid command, held
        assert rows[k]["failed"] in ("1", "True", "true")
    te = m["tracking_error_m"]
    assert isinstance(te, dict) and math.isfinite(te["mean"])
    assert m["complete"] is True


def test_without_faults_the_guard_changes_nothing(tmp_path: Path) -> None:
    plug = load_scenario(write_scenario(tmp_path, params="{mode: none}", duration=3.0))
    base = load_scenario(write_scenario(tmp_path, kind="stanley", plugin=None, name="b.yaml"))
    base = base.model_copy(update={"duration_s": 3.0})
    a = simulate(plug, include_timing=False).metrics
    b = simulate(base, include_timing=False).metrics
    for key in ("tracking_error_m", "yaw_rate_error_rad_s", "sideslip_error_rad", "delay_s"):
        assert a[key] == b[key]


def _overruns(tmp_path: Path, params: str, guard: str) -> tuple[int, dict[str, object]]:
    path = write_scenario(tmp_path, params=params, duration=2.0)
    text = path.read_text(encoding="utf-8")
    path.write_text(text.replace("  params:", f"  guard: {guard}\n  params:"), encoding="utf-8")
    m = simulate(load_scenario(path), include_timing=False).metrics
    g = m["controller_guard"]
    assert isinstance(g, dict)
    return int(g["faults"]["overrun"]), g


def test_budget_null_turns_the_time_check_off(tmp_path: Path) -> None:
    n, g = _overruns(tmp_path, "{mode: slow, every: 10}", "{budget_ts: null}")
    assert n == 0 and g["budget_ms"] is None


def test_the_budget_clock(tmp_path: Path) -> None:
    # a step that sleeps 1.5 Ts (steps 9, 19, ..., 49 of 50) uses no CPU: only the wall
    # clock sees it; the CPU clock ignores it, and a loaded host, alike
    sleepy = "{mode: slow, every: 10, burn: false}"
    n_wall, g = _overruns(tmp_path, sleepy, "{clock: wall}")
    assert n_wall >= 5 and g["budget_clock"] == "wall"
    n_cpu, g = _overruns(tmp_path, sleepy, "{clock: cpu}")
    assert n_cpu == 0 and g["budget_clock"] == "cpu"
