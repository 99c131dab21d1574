"""Where hilbench finds the data it ships: the CAN database and the example scenarios.

The one source of both is the repository's top level (``dbc/`` and ``scenarios/``, as the
README and the docs name them).  ``hilbench/_shipped/`` holds two relative symlinks to them,
so a checkout or an editable install reads the top-level files, and ``pip install .`` / a wheel
copies the files behind the links into the package (setuptools follows symlinks when it
collects ``package-data``; ``tests/scripts/test_wheel.py`` checks the built wheel).  Every
module that needs one of these files asks :func:`shipped`; nothing else computes a data path.

This module stays light (standard library only): ``hilbench/cli`` imports it at start-up.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

__all__ = ["DEFAULT_DBC", "SCENARIOS_DIR", "shipped", "shipped_scenarios"]


def shipped(*parts: str) -> Path:
    """The absolute, symlink-resolved path of a shipped data file or folder.

    ``shipped("dbc", "hilbench.dbc")``, ``shipped("scenarios")``.  hilbench is installed as
    plain files (never zipped), so the package's resource root is a real directory.
    """
    root = files("hilbench").joinpath("_shipped", *parts)
    return Path(str(root)).resolve()


#: The bench's CAN database.
DEFAULT_DBC = shipped("dbc", "hilbench.dbc")
#: The shipped example scenarios (also an allowed root for ``delay.trace_file``).
SCENARIOS_DIR = shipped("scenarios")


def shipped_scenarios() -> list[Path]:
    """Every shipped scenario YAML (sweep definitions in ``sweeps/`` included), sorted."""
    return sorted(p for p in SCENARIOS_DIR.rglob("*.yaml") if p.is_file())
