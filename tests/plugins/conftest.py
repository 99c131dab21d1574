"""Fixtures: short scenarios, and the example plugin package made visible by a synthetic
entry point.

Why a synthetic entry point rather than ``pip install`` into a throwaway venv: a pip build
needs setuptools in an isolated build environment, which means the network (this bench must
not send traffic off the machine) or a pre-seeded wheel cache; a ``*.dist-info`` directory
with ``entry_points.txt`` on ``sys.path`` is exactly what an install leaves behind for
``importlib.metadata`` to find, so the discovery code under test is the same.  The
package's own pyproject.toml is checked to declare the same entry point.
"""

from __future__ import annotations

import os
import sys
import tomllib
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.helpers import ROOT

EXAMPLE = ROOT / "examples" / "hilbench-example-controller"

SCENARIO = """\
name: plugin-test
seed: 4
speed_kmh: {speed}
ts_s: 0.04
duration_s: {duration}
track:
  kind: {track}
controller:
  kind: {kind}
{extra}delay:
  kind: {delay}
  peak_ts: 3
"""


def write_scenario(
    tmp: Path,
    *,
    kind: str = "plugin",
    plugin: str | None = "tests.plugins.faulty:faulty",
    params: str = "",
    duration: float = 4.0,
    delay: str = "gaussian",
    name: str = "scn.yaml",
    fast: bool = False,
) -> Path:
    """A plugin scenario; ``fast``: 120 km/h on the centreline (the first gate after ~3 s)
    and no time budget (results independent of the host's load, as executors are compared)."""
    extra = "  guard: {budget_ts: null}\n" if fast else ""
    if plugin is not None:
        extra += f"  plugin: {plugin!r}\n"
    if params:
        extra += f"  params: {params}\n"
    p = tmp / name
    p.write_text(
        SCENARIO.format(
            duration=duration,
            kind=kind,
            extra=extra,
            delay=delay,
            speed=120.0 if fast else 80.0,
            track="iso3888-centreline" if fast else "iso3888-followable",
        ),
        encoding="utf-8",
    )
    return p


def example_entry_points() -> dict[str, str]:
    data = tomllib.loads((EXAMPLE / "pyproject.toml").read_text(encoding="utf-8"))
    eps: dict[str, str] = data["project"]["entry-points"]["hilbench.controllers"]
    return eps


@pytest.fixture
def example_installed(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    """The example package importable and its entry points listed (here and in children)."""
    site = tmp_path / "site"
    info = site / "hilbench_example_controller-0.1.0.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(
        "Metadata-Version: 2.1\nName: hilbench-example-controller\nVersion: 0.1.0\n",
        encoding="utf-8",
    )
    lines = ["[hilbench.controllers]"] + [f"{k} = {v}" for k, v in example_entry_points().items()]
    (info / "entry_points.txt").write_text("\n".join(lines) + "\n", encoding="utf-8")
    paths = [str(site), str(EXAMPLE / "src")]
    for p in paths:
        monkeypatch.syspath_prepend(p)
    old = os.environ.get("PYTHONPATH")
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([*paths, *([old] if old else [str(ROOT)])]))
    yield site
    for mod in [m for m in sys.modules if m.startswith("hilbench_example_controller")]:
        del sys.modules[mod]
