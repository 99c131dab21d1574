"""The plant kinds by name: ``plant.kind`` -> a builder (docs/plant.md)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from hilbench.plant.base import Plant, Pose
from hilbench.scenario.model import Scenario
from hilbench.vehicle.params import VehicleParams
from hilbench.vehicle.plant import VehiclePlant

__all__ = ["PlantBuilder", "make_plant", "plant_kinds"]

PlantBuilder = Callable[[Scenario, VehicleParams, Pose, Path | None], Plant]
"""(scenario, vehicle parameters, start pose, base directory of relative files) -> plant."""


def _single_track(scn: Scenario, params: VehicleParams, pose: Pose, base: Path | None) -> Plant:
    plant = VehiclePlant(params, dt=scn.plant.dt_s, vx_target=pose.vx)
    plant.reset(x=pose.x, y=pose.y, psi=pose.psi)
    return plant


def _commonroad_mb(scn: Scenario, params: VehicleParams, pose: Pose, base: Path | None) -> Plant:
    from hilbench.plant.commonroad import CommonRoadMbPlant

    return CommonRoadMbPlant(params, dt=scn.plant.dt_s, pose=pose)


def _fmu(scn: Scenario, params: VehicleParams, pose: Pose, base: Path | None) -> Plant:
    from hilbench.plant.fmu import FmuPlant, fmu_path

    return FmuPlant(fmu_path(scn, base), scn.plant, pose=pose)


_REGISTRY: dict[str, PlantBuilder] = {
    "single-track": _single_track,
    "commonroad-mb": _commonroad_mb,
    "fmu": _fmu,
}


def plant_kinds() -> tuple[str, ...]:
    """The registered plant kinds, sorted."""
    return tuple(sorted(_REGISTRY))


def make_plant(
    scn: Scenario, params: VehicleParams, pose: Pose, *, base_dir: Path | None = None
) -> Plant:
    """The scenario's plant (``plant.kind``) at ``pose``; relative files from ``base_dir``.

    Everything is checked here, before a run starts: a bad FMU or a missing optional
    dependency is a ConfigError in one line.
    """
    return _REGISTRY[scn.plant.kind](scn, params, pose, base_dir)
