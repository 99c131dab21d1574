"""Startup stays light: ``hilbench --version``/``--help``/completion import no heavy package.

Each check runs in a fresh interpreter (``sys.modules`` of the test process already holds
numpy and friends).  No timing assertion: what is asserted is *which* modules get imported;
the times are in docs/toolbox.md.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from hilbench import __version__
from tests.helpers import ROOT

HEAVY = ("numpy", "scipy", "cantools", "can", "osqp", "pydantic")

#: Run the CLI as the console script does; at exit, dump the heavy modules to stderr as JSON.
_PROBE = """
import atexit, json, sys
heavy = set(sys.argv[1].split(","))
def dump() -> None:
    mods = sorted(m for m in sys.modules if m.split(".")[0] in heavy)
    sys.stderr.write("\\nHEAVY " + json.dumps(mods) + "\\n")
atexit.register(dump)
sys.argv = ["hilbench", *sys.argv[2:]]
from hilbench.cli.app import main
main()
"""


def _python(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env={**os.environ, **(env or {})},
        timeout=120,
        check=False,
    )


def _heavy_after(*argv: str, env: dict[str, str] | None = None) -> tuple[list[str], str]:
    """(heavy modules imported, stdout) of ``hilbench ARGV`` in a fresh interpreter."""
    proc = _python("-c", _PROBE, ",".join(HEAVY), *argv, env=env)
    line = [ln for ln in proc.stderr.splitlines() if ln.startswith("HEAVY ")]
    assert line, proc.stderr
    mods = json.loads(line[-1].removeprefix("HEAVY "))
    assert isinstance(mods, list)
    return [str(m) for m in mods], proc.stdout


def test_import_app_imports_no_heavy_module() -> None:
    code = (
        "import hilbench.cli.app, sys; print(sorted(m for m in sys.modules if m.split('.')[0] "
        f"in {set(HEAVY)!r}))"
    )
    proc = _python("-c", code)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"


def test_import_app_imports_only_the_cli_of_hilbench() -> None:
    code = (
        "import hilbench.cli.app, json, sys; "
        "print(json.dumps(sorted(m for m in sys.modules if m.split('.')[0] == 'hilbench')))"
    )
    proc = _python("-c", code)
    assert proc.returncode == 0, proc.stderr
    mods = json.loads(proc.stdout)
    outside = [m for m in mods if not m.startswith("hilbench.cli") and m != "hilbench"]
    assert outside == ["hilbench.constants", "hilbench.errors", "hilbench.resources"]  # stdlib only


@pytest.mark.slow
@pytest.mark.parametrize(
    "argv",
    [
        ("--version",),
        ("--help",),
        ("export", "--help"),
        ("node", "--help"),
        ("compare", "--help"),
        ("vcan", "up", "--help"),
    ],
)
def test_help_and_version_stay_light(argv: tuple[str, ...]) -> None:
    mods, out = _heavy_after(*argv)
    assert mods == []
    assert out.strip()


def test_command_name_completion_stays_light() -> None:
    env = {"_HILBENCH_COMPLETE": "complete_bash", "COMP_WORDS": "hilbench ex", "COMP_CWORD": "1"}
    mods, out = _heavy_after(env=env)
    assert out.split() == ["export"]
    assert mods == []


def test_option_completion_imports_only_typers_pydantic() -> None:
    """Completing inside a command parses its arguments; typer 0.29 coerces them through
    pydantic (its own dependency, docs/toolbox.md), but nothing of the bench is imported."""
    env = {
        "_HILBENCH_COMPLETE": "complete_bash",
        "COMP_WORDS": "hilbench export run.log --to ",
        "COMP_CWORD": "4",
    }
    mods, out = _heavy_after(env=env)
    assert out.split() == ["blf", "asc", "csv", "mf4"]
    assert [m for m in mods if m.split(".")[0] != "pydantic"] == []


def test_python_m_hilbench_version() -> None:
    proc = _python("-m", "hilbench", "--version")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == f"hilbench {__version__}"


def test_schema_imports_the_scenario_model_only() -> None:
    """``hilbench schema`` needs pydantic and the model, not python-can, cantools, asammdf or
    numpy (hilbench.convert loads its exporters on first use)."""
    mods, out = _heavy_after("schema")
    assert json.loads(out)["title"] == "hilbench scenario"
    assert {m.split(".")[0] for m in mods} <= {"pydantic"}
    code = (
        "import hilbench.scenario.schema, sys; print(sorted({'asammdf', 'can'} & set(sys.modules)))"
    )
    proc = _python("-c", code)
    assert proc.stdout.strip() == "[]", proc.stderr
