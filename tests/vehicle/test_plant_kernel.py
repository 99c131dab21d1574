"""The compiled plant kernel (hilbench.kernels) takes the same RK4 steps as the Python stepper
and the readable reference, to the last bit, on every tyre law and option."""

from __future__ import annotations

import dataclasses

import pytest

from hilbench import kernels
from hilbench.vehicle.params import VehicleParams
from hilbench.vehicle.plant import VehiclePlant
from hilbench.vehicle.tyre import StiffnessLaw

pytestmark = pytest.mark.skipif(
    not kernels.enabled(), reason="numba not installed (the fast extra): nothing compiled to test"
)


def _params(kind: str) -> VehicleParams:
    base = VehicleParams()
    if kind == "paper":
        return base
    if kind == "low-mu-heavy":
        return dataclasses.replace(base, mu=0.3, mass=base.mass * 1.4)
    # equal axle loads: the Pacejka '89 fit is infeasible and the linear law is used
    return dataclasses.replace(base, lf=0.5 * (base.lf + base.lr), lr=0.5 * (base.lf + base.lr))


@pytest.mark.parametrize("params", ["paper", "low-mu-heavy", "equal-axles"])
@pytest.mark.parametrize(
    ("tyre", "load_transfer", "vx"),
    [("magic-formula", True, 33.3), ("linear", False, 20.0), ("magic-formula", False, 3.0)],
)
def test_kernel_equals_python_stepper_and_reference_bit_for_bit(
    params: str, tyre: str, load_transfer: bool, vx: float
) -> None:
    p = _params(params)
    if params == "equal-axles":
        assert StiffnessLaw.fit(p).kind == "linear"
    made = [
        VehiclePlant(p, vx_target=vx, tyre=tyre, load_transfer=load_transfer)  # type: ignore[arg-type]
        for _ in range(3)
    ]
    compiled, stepper, reference = made
    assert compiled._kernel_c is not None
    stepper._kernel_c = None  # the Python stepper
    reference._stepper = None  # the readable RK4
    for plant in made:
        plant._vx = 0.5 * vx  # the speed loop starts saturated
    targets = [0.0, 0.6, -0.6, 0.02, -0.3, 0.6, 0.0, -0.01] * 4
    for target in targets:
        a = compiled.advance(target, 0.1)
        b = stepper.advance(target, 0.1)
        c = reference.advance(target, 0.1)
        assert a == b == c
        assert compiled.sbw.ref == stepper.sbw.ref == reference.sbw.ref


def test_kind_names_what_runs() -> None:
    assert kernels.kind().startswith("numba ")
