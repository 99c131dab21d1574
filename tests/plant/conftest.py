"""The test FMU (pythonfmu, built once per session into a temporary directory) and the
scenarios that use it: the paper's DLC with the plant swapped for the FMU."""

from __future__ import annotations

import shutil
import zipfile
from collections.abc import Callable
from pathlib import Path

import pytest
import yaml

from hilbench.scenario import Scenario, load_scenario

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "scenarios" / "paper-dlc-120.yaml"
SLAVE = Path(__file__).with_name("singletrack_slave.py")

#: The variable map of the test FMU (tests/plant/singletrack_slave.py).
FMU_PLANT: dict[str, object] = {
    "kind": "fmu",
    "fmu_file": "SingleTrack.fmu",
    "inputs": {"steer_angle": "delta_cmd"},
    "outputs": {
        "x": "x",
        "y": "y",
        "psi": "psi",
        "vx": "vx",
        "vy": "vy",
        "yaw_rate": "r",
        "steer_angle": "delta",
        "steer_rate": "delta_rate",
        "ay": "ay",
        "alpha_f": "alpha_f",
        "alpha_r": "alpha_r",
    },
    "start": {"x": "x0", "y": "y0", "psi": "psi0", "vx": "vx0"},
    "parameters": {"dt": 0.001},  # the slave's own step: plant.dt_s
}


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A directory holding SingleTrack.fmu, built from our own single-track plant."""
    pytest.importorskip("fmpy")
    builder = pytest.importorskip("pythonfmu.builder")
    out = tmp_path_factory.mktemp("fmu")
    built = Path(builder.FmuBuilder.build_FMU(SLAVE, dest=out / "SingleTrack.fmu"))
    assert built.is_file() and zipfile.is_zipfile(built)
    return out


def write_scenario(
    directory: Path, plant: dict[str, object], *, name: str = "fmu", **top: object
) -> Path:
    """The paper's scenario with ``plant`` (and top-level ``top``) written into ``directory``."""
    data = yaml.safe_load(PAPER.read_text(encoding="utf-8"))
    data["plant"] = plant
    data["name"] = name
    data.update(top)
    path = directory / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


@pytest.fixture
def fmu_scenario(fmu_dir: Path, tmp_path: Path) -> Callable[..., tuple[Scenario, Path]]:
    """(scenario, its directory) with the test FMU copied beside it; ``plant`` overrides."""

    def make(**plant: object) -> tuple[Scenario, Path]:
        shutil.copy(fmu_dir / "SingleTrack.fmu", tmp_path / "SingleTrack.fmu")
        cfg = {**FMU_PLANT, **plant}
        path = write_scenario(tmp_path, cfg)
        return load_scenario(path), tmp_path

    return make
