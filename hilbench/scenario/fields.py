"""Field types the scenario's sections share: bounded numbers and the frozen base model."""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

__all__ = ["Coeff", "DelayS", "Frozen", "NonNeg", "Pos", "Prob", "Weight"]

Pos = Annotated[float, Field(gt=0)]
NonNeg = Annotated[float, Field(ge=0)]
Prob = Annotated[float, Field(ge=0, le=1)]
Coeff = Annotated[
    float,
    Field(
        ge=-1e4,
        le=1e4,
        description=(
            "Eq. 8 coefficient (Table 4); |value| <= 1e4, far beyond the PSO search box, so "
            "Np stays a finite number of steps."
        ),
    ),
]
Weight = Annotated[
    float,
    Field(
        le=1e12,
        description=(
            "Cost weight; at most 1e12: weights further apart than that leave the QP's "
            "Hessian beyond double precision and every solve fails."
        ),
    ),
]
DelayS = Annotated[
    float,
    Field(
        le=10,
        description=(
            "Delay parameter [s], at most 10 s (as faults.reorder.extra_delay_s): a longer "
            "gateway delay is a link outage, modelled by faults.outages."
        ),
    ),
]


class Frozen(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)
