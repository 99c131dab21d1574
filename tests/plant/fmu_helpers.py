"""The test FMU of tests/plant (our own single-track plant, built with pythonfmu) and the
scenarios that use it; shared with the vcan tier (tests/vcan/test_vcan_fmu.py)."""

from __future__ import annotations

import zipfile
from pathlib import Path

import yaml

from tests.helpers import PAPER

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


def build_test_fmu(out: Path) -> Path:
    """Build SingleTrack.fmu into ``out`` (needs pythonfmu)."""
    from pythonfmu.builder import FmuBuilder

    built = Path(FmuBuilder.build_FMU(SLAVE, dest=out / "SingleTrack.fmu"))
    assert built.is_file() and zipfile.is_zipfile(built)
    return built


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
