"""The plugin on the bench (VCU node, virtual bus, lockstep): faults contained as in the
simulation, every period logged, the guard's counts in metrics.json."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

from hilbench.nodes import run_bench
from hilbench.scenario import load_scenario
from hilbench.sim.runner import simulate

from .conftest import write_scenario


def test_plugin_faults_on_the_bench_match_the_simulation(tmp_path: Path) -> None:
    path = write_scenario(tmp_path, params="{mode: cycle, every: 5}", duration=3.0)
    scn = load_scenario(path)
    bench = run_bench(scn, out_dir=tmp_path / "bench", interface="virtual", ready_timeout_s=600)
    sim = simulate(scn, out_dir=tmp_path / "sim", bus_quantisation=True)  # as the frames carry it
    mb = json.loads((tmp_path / "bench" / "metrics.json").read_text(encoding="utf-8"))
    assert mb["complete"] is True and mb["controller"] == "plugin:tests.plugins.faulty:faulty"
    gb, gs = mb["controller_guard"], sim.metrics["controller_guard"]
    assert isinstance(gs, dict)
    # cycle: raise, nan, range, slow on steps 4, 9, 14, ...: 15 faults in 75 periods
    assert gb["faults"]["raised"] == gs["faults"]["raised"] == 4
    assert gb["faults"]["non_finite"] == gs["faults"]["non_finite"] == 4
    assert gb["faults"]["out_of_range"] == gs["faults"]["out_of_range"] == 4
    assert gb["faults"]["overrun"] >= 3 and gs["faults"]["overrun"] >= 3
    # the bus never saw a command it could not carry; every period was logged
    assert mb["faults"]["command_fallbacks"] == 0
    assert mb["solver_failures"] == gb["replaced"]
    with (tmp_path / "bench" / "trace.csv").open(encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert [int(r["k"]) for r in rows] == list(range(75))
    assert all(math.isfinite(float(r["cmd"])) for r in rows)
    with (tmp_path / "bench" / "vcu.csv").open(encoding="utf-8") as f:
        status = [r["status"] for r in csv.DictReader(f)]
    assert status.count("guard-raised") == 4 and status.count("guard-non_finite") == 4
    if gb["faults"]["overrun"] == gs["faults"]["overrun"] == 3:  # no load-induced overrun
        # the same commands as the simulation with the bus's quantisation, to the digit
        with (tmp_path / "sim" / "trace.csv").open(encoding="utf-8") as f:
            assert [r["cmd"] for r in rows] == [r["cmd"] for r in csv.DictReader(f)]
    assert bench.metrics["controller_guard"] == gb
