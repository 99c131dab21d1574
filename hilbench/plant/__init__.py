"""hilbench.plant: the plant kinds the SBW/plant core can step (docs/plant.md).

Every kind is a :class:`Plant`: ``advance(target_delta, duration)`` holds the target
front-wheel angle for ``duration`` s (whole plant steps) and returns the state at the end.
:func:`make_plant` builds the scenario's kind at a start pose.
"""

from hilbench.plant.base import Plant, PlantError, Pose
from hilbench.plant.registry import make_plant, plant_kinds

__all__ = ["Plant", "PlantError", "Pose", "make_plant", "plant_kinds"]
