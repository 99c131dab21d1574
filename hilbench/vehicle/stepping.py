"""Fixed-step plant time, shared by every plant model: ``t = t0 + steps dt``.

A plant advances in whole steps of ``dt`` (:func:`whole_steps` refuses a duration that is not
one), and its clock counts steps rather than summing ``dt`` (no drift over a long run).
"""

from __future__ import annotations

import math

from hilbench.errors import ConfigError
from hilbench.vehicle.state import VehicleState

__all__ = ["FixedStep", "whole_steps"]


def whole_steps(duration: float, dt: float, who: str) -> int:
    """``duration`` in plant steps of ``dt``; ConfigError unless a whole number (1e-9 s)."""
    if not (math.isfinite(duration) and duration >= 0.0):
        raise ConfigError(f"{who}.advance: duration must be >= 0 s, got {duration}")
    steps = round(duration / dt)
    if abs(steps * dt - duration) > 1e-9:
        raise ConfigError(f"{who}.advance: duration {duration} s is not a multiple of dt {dt} s")
    return steps


class FixedStep:
    """``state`` and ``t`` of a plant that keeps ``_state``, ``_t0``, ``_steps`` and ``dt``."""

    dt: float
    _t0: float = 0.0
    _steps: int
    _state: VehicleState

    @property
    def state(self) -> VehicleState:
        """The state at the end of the last ``advance`` (or at reset)."""
        return self._state

    @property
    def t(self) -> float:
        """Plant time, s."""
        return self._t0 + self._steps * self.dt
