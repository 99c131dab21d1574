"""The plant section: the built-in single track or an FMU, and the FMU's variable map."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from hilbench.scenario.fields import Frozen

__all__ = [
    "PLANT_INPUTS",
    "PLANT_OPTIONAL_OUTPUTS",
    "PLANT_OUTPUTS",
    "PLANT_START",
    "FmuVar",
    "FmuVariable",
    "PlantConfig",
]


class FmuVariable(Frozen):
    """One FMU variable of the plant's variable map: ``fmu = scale * hilbench + offset``.

    In YAML a bare name stands for ``{name: NAME}`` (scale 1, offset 0).

    hilbench's side is in SI units (m, rad, m/s, rad/s, m/s^2); ``scale`` and ``offset``
    convert to the FMU's (a yaw angle in degrees: ``scale: 57.29577951308232``).
    """

    name: Annotated[str, Field(min_length=1, max_length=1000)]
    scale: float = 1.0
    offset: float = 0.0

    @model_validator(mode="before")
    @classmethod
    def _name_only(cls, data: object) -> object:
        return {"name": data} if isinstance(data, str) else data

    @model_validator(mode="after")
    def _scale(self) -> FmuVariable:
        if self.scale == 0.0:
            raise ValueError("scale must not be 0")
        return self


FmuVar = FmuVariable
"""A variable map entry: a :class:`FmuVariable`, or in YAML just its name (scale 1, offset 0)."""

PLANT_INPUTS = ("steer_angle",)
"""Inputs of an FMU plant: the target front-wheel angle, rad (every one must be mapped)."""
PLANT_OUTPUTS = ("x", "y", "psi", "vx", "vy", "yaw_rate")
"""Outputs every FMU plant must map (ground-frame pose, body velocities, yaw rate)."""
PLANT_OPTIONAL_OUTPUTS = ("steer_angle", "steer_rate", "ay", "alpha_f", "alpha_r")
"""Outputs an FMU plant may map (unmapped: the commanded angle, 0, vx * yaw_rate, 0, 0)."""
PLANT_START = ("x", "y", "psi", "vx")
"""Start values an FMU plant may map (parameters or inputs set before initialisation)."""


class PlantConfig(Frozen):
    """The plant: its kind and integration step (docs/plant.md).

    ``single-track``: hilbench's own model (``vehicle.*``); ``commonroad-mb``: the
    CommonRoad multi-body model (``vehicle.*`` mapped where the meaning is the same);
    ``fmu``: an FMI 2.0 co-simulation FMU (``fmu_file``, relative to the scenario file)
    stepped every ``dt_s`` through the variable maps ``inputs``, ``outputs`` and ``start``,
    with ``parameters`` set before initialisation.
    """

    kind: Literal["single-track", "commonroad-mb", "fmu"] = "single-track"
    dt_s: Annotated[float, Field(gt=0, le=0.01)] = 0.001
    fmu_file: str | None = Field(
        default=None,
        description=(
            "FMI 2.0 co-simulation FMU (kind fmu), relative to the scenario file (inside its "
            "directory tree or the repository's scenarios/)."
        ),
    )
    inputs: dict[Literal["steer_angle"], FmuVar] = Field(
        default_factory=dict,
        description="FMU inputs by hilbench quantity: steer_angle (target front-wheel angle, rad).",
    )
    outputs: dict[
        Literal[
            "x",
            "y",
            "psi",
            "vx",
            "vy",
            "yaw_rate",
            "steer_angle",
            "steer_rate",
            "ay",
            "alpha_f",
            "alpha_r",
        ],
        FmuVar,
    ] = Field(
        default_factory=dict,
        description=(
            "FMU outputs by hilbench quantity: x, y (m), psi (rad), vx, vy (m/s), yaw_rate "
            "(rad/s) required; steer_angle (rad), steer_rate (rad/s), ay (m/s^2), alpha_f, "
            "alpha_r (axle slip angles, rad) optional."
        ),
    )
    start: dict[Literal["x", "y", "psi", "vx"], FmuVar] = Field(
        default_factory=dict,
        description=(
            "FMU parameters (or inputs) set to the start pose x, y (m), psi (rad) and speed "
            "vx (m/s) before initialisation; unmapped ones keep the FMU's own start values."
        ),
    )

    parameters: dict[Annotated[str, Field(min_length=1, max_length=1000)], float] = Field(
        default_factory=dict,
        description="FMU parameters (Real, by variable name) set before initialisation, FMU units.",
    )

    @model_validator(mode="after")
    def _kind(self) -> PlantConfig:
        if self.kind != "fmu":
            fmu_only = ("fmu_file", "inputs", "outputs", "start", "parameters")
            used = [f for f in fmu_only if getattr(self, f)]
            if used:
                names = ", ".join(used)
                raise ValueError(f"kind {self.kind!r} does not use {names} (kind fmu does)")
            return self
        if not self.fmu_file:
            raise ValueError("kind 'fmu' needs fmu_file")
        missing = [q for q in PLANT_INPUTS if q not in self.inputs]
        if missing:
            raise ValueError(f"kind 'fmu' needs inputs for {', '.join(missing)}")
        missing = [q for q in PLANT_OUTPUTS if q not in self.outputs]
        if missing:
            raise ValueError(f"kind 'fmu' needs outputs for {', '.join(missing)}")
        return self
