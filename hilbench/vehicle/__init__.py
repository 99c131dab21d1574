"""hilbench.vehicle: the single-track vehicle plant and its steer-by-wire actuator.

See docs/plant.md for the equations, parameters and assumptions.
"""

from hilbench.vehicle.params import GRAVITY, VehicleParams
from hilbench.vehicle.plant import TyreModel, VehiclePlant
from hilbench.vehicle.state import VehicleState
from hilbench.vehicle.steering import SbwGains, SteerByWire
from hilbench.vehicle.tyre import StiffnessLaw, magic_formula, magic_formula_b

__all__ = [
    "GRAVITY",
    "SbwGains",
    "SteerByWire",
    "StiffnessLaw",
    "TyreModel",
    "VehicleParams",
    "VehiclePlant",
    "VehicleState",
    "magic_formula",
    "magic_formula_b",
]
