"""``plant.kind: fmu``: the test FMU (our own single-track plant) against the native plant.

Tolerance: zero.  The FMU runs the very same :class:`VehiclePlant` one ``fmi2DoStep`` of
``plant.dt_s`` at a time, holding the same target, and fmpy moves float64 values unchanged,
so every state must come out bit for bit equal: trace.csv (sim) and bus.log (bench) are
compared byte for byte.  A third-party FMU of the same vehicle would differ by its own
integrator; that is a modelling difference, not the plant interface's.
"""

from __future__ import annotations

import json
import re
import sys
import zipfile
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import can
import pytest
from typer.testing import CliRunner

from hilbench.bus.netns import netns_available
from hilbench.cli.app import app
from hilbench.core.build import build_sbw
from hilbench.errors import ConfigError, NodeError
from hilbench.nodes import run_bench
from hilbench.plant import PlantError
from hilbench.scenario import Scenario, load_scenario
from hilbench.sim.runner import simulate

from .fmu_helpers import FMU_PLANT, write_scenario

MakeScenario = Callable[..., tuple[Scenario, Path]]
runner = CliRunner()


def _native(d: Path) -> Scenario:
    return load_scenario(write_scenario(d, {"kind": "single-track"}, name="native"))


@pytest.mark.slow
def test_fmu_plant_in_sim_equals_native_plant(fmu_scenario: MakeScenario) -> None:
    scn, d = fmu_scenario()
    fmu = simulate(scn, base_dir=d, out_dir=d / "fmu", include_timing=False)
    nat = simulate(_native(d), base_dir=d, out_dir=d / "native", include_timing=False)
    assert fmu.steps == nat.steps > 300  # the whole double lane change
    assert fmu.metrics["complete"] is True
    assert (d / "fmu" / "trace.csv").read_bytes() == (d / "native" / "trace.csv").read_bytes()
    assert fmu.metrics["tracking_error_m"] == nat.metrics["tracking_error_m"]


def test_fmu_plant_steps_like_the_native_plant_between_cycle_starts(
    fmu_scenario: MakeScenario,
) -> None:
    """The core drives both plants through the same advance() calls: same states at every
    sample, to the bit (cycle starts 7 ms after the samples: 7 + 13 ms steps per period)."""
    scn, d = fmu_scenario()
    scn = scn.model_copy(update={"sbw": scn.sbw.model_copy(update={"phase_s": 0.007})})
    core_f, _, _ = build_sbw(scn, base_dir=d)
    core_n, _, _ = build_sbw(_native(d).model_copy(update={"sbw": scn.sbw}), base_dir=d)
    try:
        for k in range(60):
            target = 0.02 if k % 10 < 5 else -0.015
            core_f.target = core_n.target = target
            core_f.advance((k + 1) * scn.ts_s)
            core_n.advance((k + 1) * scn.ts_s)
            # the axle forces are not in the variable map (trace.csv and the bus omit them)
            assert core_f.state == replace(core_n.state, fyf=0.0, fyr=0.0), k
    finally:
        core_f.plant.close()


@pytest.mark.slow
def test_fmu_plant_on_the_virtual_bench_equals_native_and_is_deterministic(
    fmu_scenario: MakeScenario,
) -> None:
    scn, d = fmu_scenario()
    a = run_bench(scn, out_dir=d / "a", base_dir=d, interface="virtual", include_timing=False)
    run_bench(scn, out_dir=d / "b", base_dir=d, interface="virtual", include_timing=False)
    run_bench(_native(d), out_dir=d / "n", base_dir=d, interface="virtual", include_timing=False)
    log_a = (d / "a" / "bus.log").read_bytes()
    assert a.metrics["complete"] is True and log_a.count(b"\n") > 5000
    # determinism: same FMU + scenario + seed -> the same log, byte for byte
    assert log_a == (d / "b" / "bus.log").read_bytes()
    # equal to the native plant: every frame of the run (the state frames carry the plant)
    assert log_a == (d / "n" / "bus.log").read_bytes()
    assert (d / "a" / "trace.csv").read_bytes() == (d / "n" / "trace.csv").read_bytes()


def _rewrite(src: Path, dst: Path, edit: Callable[[str], str]) -> Path:
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = edit(data.decode()).encode()
            zout.writestr(item, data)
    return dst


_ME = '<ModelExchange modelIdentifier="SingleTrack"/>'
_XML_EDITS: dict[str, Callable[[str], str]] = {
    "fmi-1.0": lambda s: s.replace('fmiVersion="2.0"', 'fmiVersion="1.0"'),
    "fmi-3.0": lambda s: s.replace('fmiVersion="2.0"', 'fmiVersion="3.0"'),
    "model-exchange-only": lambda s: (
        s[: s.index("<CoSimulation")] + _ME + s[s.index("/>", s.index("<CoSimulation")) + 2 :]
    ),
}

# case -> (FMU edit or plant-map change, phrase of the one line)
BAD_FMUS: dict[str, tuple[str | dict[str, object], str]] = {
    "not-a-zip": ("text", "plant.fmu_file: {fmu}: expected an FMU (a zip archive)"),
    "fmi-1.0": ("xml", "plant.fmu_file: {fmu}: expected FMI 2.0, got FMI 1.0"),
    "fmi-3.0": ("xml", "plant.fmu_file: {fmu}: expected FMI 2.0, got FMI 3.0"),
    "model-exchange-only": (
        "xml",
        "plant.fmu_file: {fmu}: expected an FMU with co-simulation, got model exchange only",
    ),
    "missing-variable": (
        {"outputs": {**FMU_PLANT["outputs"], "y": "lateral"}},  # type: ignore[dict-item]
        "plant.outputs.y: expected a variable of {fmu}, got 'lateral' (no such variable)",
    ),
    "output-is-an-input": (
        {"outputs": {**FMU_PLANT["outputs"], "x": "delta_cmd"}},  # type: ignore[dict-item]
        "plant.outputs.x: expected a variable with causality output, got 'delta_cmd' "
        "with causality input",
    ),
    "input-is-an-output": (
        {"inputs": {"steer_angle": "delta"}},
        "plant.inputs.steer_angle: expected a variable with causality input, got 'delta'",
    ),
    "start-is-an-output": (
        {"start": {"vx": "vx"}},
        "plant.start.vx: expected a variable with causality parameter or input, got 'vx'",
    ),
    "parameter-is-an-output": (
        {"parameters": {"ay": 1.0}},
        "plant.parameters.ay: expected a settable Real parameter, got 'ay'",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_FMUS))
def test_bad_fmu_is_one_line_and_exit_2(
    fmu_scenario: MakeScenario, tmp_path: Path, case: str
) -> None:
    change, phrase = BAD_FMUS[case]
    plant = dict(change) if isinstance(change, dict) else {}
    _scn, d = fmu_scenario(**plant)
    fmu = d / "SingleTrack.fmu"
    if change == "text":
        fmu.write_text("not an archive\n")
    elif change == "xml":
        good = fmu.rename(d / "good.fmu")
        _rewrite(good, fmu, _XML_EDITS[case])
    path = d / "fmu.yaml"
    for cmd in ("sim", "run"):
        out = tmp_path / f"out-{cmd}"
        args = [cmd, str(path), "-o", str(out), "-q"] + (["-i", "virtual"] if cmd == "run" else [])
        res = runner.invoke(app, args)
        assert res.exit_code == 2, (cmd, res.exit_code, res.stderr, res.stdout)
        err = res.stderr
        assert err.startswith("error: ") and err.count("\n") == 1, err
        assert "Traceback" not in err + res.stdout
        assert phrase.format(fmu=fmu) in err, (phrase, err)
        assert not out.exists()  # checked before the run directory is made


def test_fmu_file_is_confined_like_trace_files(fmu_dir: Path, tmp_path: Path) -> None:
    d = tmp_path / "scen"
    d.mkdir()
    path = write_scenario(d, {**FMU_PLANT, "fmu_file": str(fmu_dir / "SingleTrack.fmu")})
    with pytest.raises(ConfigError, match=r"plant\.fmu_file: expected a path inside"):
        load_scenario(path)
    path = write_scenario(d, {**FMU_PLANT, "fmu_file": "none.fmu"})
    with pytest.raises(ConfigError, match=r"plant\.fmu_file: expected an existing file"):
        load_scenario(path)


def test_missing_fmpy_names_the_extra(
    fmu_scenario: MakeScenario, monkeypatch: pytest.MonkeyPatch
) -> None:
    scn, d = fmu_scenario()
    monkeypatch.setitem(sys.modules, "fmpy", None)  # import fmpy -> ImportError
    with pytest.raises(ConfigError, match=r"pip install 'hilbench\[fmu\]'"):
        build_sbw(scn, base_dir=d)


FAILURES = {
    # the FMU's own words travel with fmpy's status (tests/plant/singletrack_slave.py)
    "crashing-step": (
        {"fail_at": 2.0},
        "failed at t=2.000000 s: fmi2DoStep failed with status 2 (discard); "
        'the FMU said: "wheel-speed sensor lost at t=2.000 s"',
    ),
    "nan-output": ({"nan_at": 2.0}, "output y (y) is nan at t=2.020000 s"),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(FAILURES))
def test_fmu_failing_mid_run_ends_the_sim_cleanly(fmu_scenario: MakeScenario, case: str) -> None:
    params, phrase = FAILURES[case]
    scn, d = fmu_scenario(parameters={"dt": 0.001, **params})
    with pytest.raises(PlantError, match=re.escape(phrase)):
        simulate(scn, base_dir=d, out_dir=d / "out", include_timing=False)
    metrics = json.loads((d / "out" / "metrics.json").read_text())
    assert metrics["complete"] is False and phrase in metrics["failure"]
    rows = (d / "out" / "trace.csv").read_text().splitlines()
    assert len(rows) - 1 == 100  # the periods before t = 2 s, each recorded whole
    # the CLI: one line, exit 1 (a failure during the run, not bad input)
    res = runner.invoke(app, ["sim", str(d / "fmu.yaml"), "-o", str(d / "cli"), "-q"])
    assert res.exit_code == 1 and res.stderr.count("\n") == 1 and phrase in res.stderr
    cli = json.loads((d / "cli" / "metrics.json").read_text())  # the partial run is kept
    assert cli["complete"] is False and cli["samples"] == 100 and phrase in cli["failure"]


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(FAILURES))
def test_fmu_failing_mid_run_ends_the_bench_cleanly(fmu_scenario: MakeScenario, case: str) -> None:
    params, phrase = FAILURES[case]
    scn, d = fmu_scenario(parameters={"dt": 0.001, **params})
    with pytest.raises(NodeError, match=re.escape(phrase)):
        run_bench(scn, out_dir=d / "out", base_dir=d, interface="virtual", include_timing=False)
    metrics = json.loads((d / "out" / "metrics.json").read_text())
    assert metrics["complete"] is False
    assert "plant failed" in metrics["failure"] and phrase in metrics["failure"]
    # the log is intact: every line decodes, and it runs up to the failure (~2 s of 9)
    bus = metrics["bus"]
    assert bus["truncated_lines"] == 0 and bus["crc_errors"] == 0
    assert 95 <= metrics["samples"] <= 101


@pytest.mark.slow
def test_fmu_plant_in_node_processes_equals_native(fmu_scenario: MakeScenario) -> None:
    """udp-netns: the plant is its own process (it loads the FMU there), frames as in the
    virtual native run, one by one."""
    ok, why = netns_available()
    if not ok:
        pytest.skip(why)
    scn, d = fmu_scenario()
    res = run_bench(
        scn,
        out_dir=d / "p",
        base_dir=d,
        interface="udp-netns",
        include_timing=False,
        ready_timeout_s=300.0,
    )
    run_bench(_native(d), out_dir=d / "n", base_dir=d, interface="virtual", include_timing=False)
    assert res.metrics["complete"] is True
    assert _frames(d / "p" / "bus.log") == _frames(d / "n" / "bus.log")


def _frames(path: Path) -> list[tuple[int, bytes]]:
    return [(m.arbitration_id, bytes(m.data)) for m in can.CanutilsLogReader(str(path))]
