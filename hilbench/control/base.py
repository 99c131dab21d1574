"""The controller interface: plain objects with a step method, testable without CAN."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from hilbench.delay.types import DelayFeedback
from hilbench.vehicle.state import VehicleState

__all__ = ["ControlOutput", "Controller"]


@dataclass(frozen=True, slots=True)
class ControlOutput:
    """One controller step's result.

    ``delta`` is the target front-wheel angle in rad (always finite, within the configured
    limit); ``solve_s`` the wall time of the whole step (model update + QP); ``status`` the
    QP status text; ``failed`` true when the fallback (shifted previous plan) was used;
    ``np``/``nc`` the horizons used; ``delay_bound_steps`` the delay upper bound the
    controller assumed (0 for delay-blind controllers); ``delay_estimate_s`` its delay input.
    """

    delta: float
    solve_s: float
    status: str
    failed: bool
    np: int
    nc: int
    delay_bound_steps: int = 0
    delay_estimate_s: float = 0.0


class Controller(Protocol):
    """A lateral controller: called once per sample period Ts with the sampled state."""

    name: str

    def reset(self) -> None:
        """Forget all history (commands sent, delay observations, warm starts)."""
        ...

    def step(self, state: VehicleState, feedback: DelayFeedback) -> ControlOutput:
        """Compute the target front-wheel angle to send at ``state.t``."""
        ...

    @property
    def failures(self) -> int:
        """How many steps used the fallback command."""
        ...
