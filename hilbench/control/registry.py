"""Controllers by name: the scenario's ``controller.kind`` picks one of these."""

from __future__ import annotations

from collections.abc import Callable

from hilbench.control.model import ModelParams
from hilbench.control.predictive import PredictiveController, Strategy
from hilbench.errors import ConfigError
from hilbench.scenario.model import ControllerConfig
from hilbench.track.base import Track

__all__ = ["CONTROLLERS", "make_controller"]

#: name -> (strategy, hard constraints by default).  MPC is G's fixed-horizon delay-blind MPC;
#: AMPC adds the Eq. 8 horizon and Eq. 18's state constraints; UM-AMPC adds the uncertain
#: delayed-input model; the delay predictor is the production fix: one fixed delay (the median
#: observed one) propagated through the buffered commands.
CONTROLLERS: dict[str, Callable[[bool], Strategy]] = {
    "mpc": lambda hard: Strategy(adaptive_horizon=False, delay_model="none", hard_constraints=hard),
    "ampc": lambda hard: Strategy(adaptive_horizon=True, delay_model="none", hard_constraints=hard),
    "um-ampc": lambda hard: Strategy(
        adaptive_horizon=True, delay_model="uncertain", hard_constraints=hard
    ),
    "delay-predictor": lambda hard: Strategy(
        adaptive_horizon=False, delay_model="fixed", hard_constraints=hard
    ),
}


def make_controller(
    cfg: ControllerConfig, *, track: Track, params: ModelParams, ts: float, mu: float
) -> PredictiveController:
    """Build the controller named by ``cfg.kind``."""
    factory = CONTROLLERS.get(cfg.kind)
    if factory is None:
        expected = f"expected one of {sorted(CONTROLLERS)}, got {cfg.kind!r}"
        raise ConfigError(f"controller.kind: {expected}")
    strategy = factory(cfg.constraints.enabled)
    return PredictiveController(cfg.kind, cfg, strategy, track=track, params=params, ts=ts, mu=mu)
