"""The plant protocol: what the SBW/plant core needs of a vehicle model."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from hilbench.errors import HilbenchError
from hilbench.vehicle.state import VehicleState

__all__ = ["Plant", "PlantError", "Pose"]


class PlantError(HilbenchError):
    """The plant failed during a run (an FMU step returned an error, an output went NaN).

    The run ends there: the bench and ``hilbench sim`` write the log and the metrics as far
    as they go, with ``"complete": false`` and this message as the ``"failure"``.
    """


@dataclass(frozen=True, slots=True)
class Pose:
    """Where a plant starts: ground-frame position (m), yaw (rad), forward speed (m/s)."""

    x: float
    y: float
    psi: float
    vx: float


class Plant(Protocol):
    """A vehicle model the SBW/plant core steps between SBW cycle starts."""

    @property
    def state(self) -> VehicleState:
        """The state at the end of the last :meth:`advance` (or at the start)."""
        ...

    def advance(self, target_delta: float, duration: float) -> VehicleState:
        """Hold ``target_delta`` (rad, front wheel) for ``duration`` s; the state at the end.

        ``duration`` is a whole number of plant steps (within 1e-9 s); ConfigError otherwise,
        PlantError if the model fails.
        """
        ...

    def close(self) -> None:
        """Release what the plant holds (an FMU instance, its unpacked files); idempotent."""
        ...
