"""The HILBENCH_* settings: defaults, one line for a bad value, the echo in the run directory."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from hilbench.cli.app import app
from hilbench.errors import ConfigError
from hilbench.settings import BOUNDS, VARIABLES, Settings, settings

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "scenarios" / "paper-dlc-120.yaml"


@pytest.fixture
def clean_env(monkeypatch: pytest.MonkeyPatch) -> pytest.MonkeyPatch:
    for name in VARIABLES:
        monkeypatch.delenv(name, raising=False)
    return monkeypatch


def test_defaults(clean_env: pytest.MonkeyPatch) -> None:
    conf = settings()
    assert conf == Settings()
    assert conf.rt == "auto" and conf.rt_spin_us == 1000.0 and conf.profile is None
    assert conf.profile_clock == "wall" and conf.lockstep_cpu == "auto" and conf.kernels == "auto"
    assert {name: conf.bound(name) for name in BOUNDS} == BOUNDS
    assert list(conf.as_dict()) == list(VARIABLES)


def test_values_are_read_and_follow_the_environment(clean_env: pytest.MonkeyPatch) -> None:
    clean_env.setenv("HILBENCH_RT", "OFF")
    clean_env.setenv("HILBENCH_RT_SPIN_US", "250")
    clean_env.setenv("HILBENCH_LOCKSTEP_CPU", "1")
    clean_env.setenv("HILBENCH_MAX_RUNS", "7")
    clean_env.setenv("HILBENCH_PROFILE", "")  # empty: unset
    conf = settings()
    assert (conf.rt, conf.rt_spin_us, conf.lockstep_cpu, conf.max_runs) == ("off", 250.0, 1, 7)
    assert conf.profile is None
    clean_env.setenv("HILBENCH_MAX_RUNS", "8")
    assert settings().max_runs == 8


@pytest.mark.parametrize(
    ("name", "value", "expected"),
    [
        ("HILBENCH_RT", "yes", "expected auto, off, got 'yes'"),
        ("HILBENCH_RT_SPIN_US", "fast", "expected microseconds, got 'fast'"),
        ("HILBENCH_PROFILE_CLOCK", "gpu", "expected wall, cpu, got 'gpu'"),
        ("HILBENCH_LOCKSTEP_CPU", "fast", "expected 'auto', 'off' or a CPU"),
        ("HILBENCH_KERNELS", "cuda", "expected auto, python, numba, got 'cuda'"),
        ("HILBENCH_MAX_PERIODS", "ten", "expected a whole number, got 'ten'"),
        ("HILBENCH_MAX_LOG_MB", "0", "expected a number >= 1, got 0"),
    ],
)
def test_a_bad_value_is_one_line_naming_the_variable(
    clean_env: pytest.MonkeyPatch, name: str, value: str, expected: str
) -> None:
    clean_env.setenv(name, value)
    with pytest.raises(ConfigError) as info:
        settings()
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(name) and expected in msg


def test_a_bad_value_stops_a_command_with_one_line(
    clean_env: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    clean_env.setenv("HILBENCH_RT", "yes")
    out = tmp_path / "sim"
    res = CliRunner().invoke(app, ["sim", str(PAPER), "-o", str(out), "-q"])
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and "HILBENCH_RT: expected auto, off" in lines[0]
    assert not out.exists()


def test_sim_and_run_echo_the_settings(clean_env: pytest.MonkeyPatch, tmp_path: Path) -> None:
    clean_env.setenv("HILBENCH_RT_SPIN_US", "250")
    clean_env.setenv("HILBENCH_MAX_RUNS", "9")
    short = ["--set", "duration_s=0.5", "-q"]
    for cmd in (["sim"], ["run", "-i", "virtual"]):
        out = tmp_path / cmd[0]
        res = CliRunner().invoke(app, [cmd[0], str(PAPER), *cmd[1:], "-o", str(out), *short])
        assert res.exit_code == 0, res.output
        echoed = json.loads((out / "settings.json").read_text())
        assert echoed == settings().as_dict()
        assert echoed["HILBENCH_RT_SPIN_US"] == 250.0 and echoed["HILBENCH_MAX_RUNS"] == 9
        assert "settings" not in json.loads((out / "metrics.json").read_text())
