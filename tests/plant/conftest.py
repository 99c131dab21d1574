"""Fixtures of the plant tests: the test FMU, built once per session into a temporary
directory, and the paper's scenario with the plant swapped for it."""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path

import pytest

from hilbench.scenario import Scenario, load_scenario

from .fmu_helpers import FMU_PLANT, build_test_fmu, write_scenario


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A directory holding SingleTrack.fmu, built from our own single-track plant."""
    pytest.importorskip("fmpy")
    pytest.importorskip("pythonfmu")
    out = tmp_path_factory.mktemp("fmu")
    build_test_fmu(out)
    return out


@pytest.fixture
def fmu_scenario(fmu_dir: Path, tmp_path: Path) -> Callable[..., tuple[Scenario, Path]]:
    """(scenario, its directory) with the test FMU copied beside it; ``plant`` overrides."""

    def make(**plant: object) -> tuple[Scenario, Path]:
        shutil.copy(fmu_dir / "SingleTrack.fmu", tmp_path / "SingleTrack.fmu")
        cfg = {**FMU_PLANT, **plant}
        path = write_scenario(tmp_path, cfg)
        return load_scenario(path), tmp_path

    return make
