"""Controllers: the linear model, the condensed QP, MPC / AMPC / UM-AMPC / delay predictor."""

from hilbench.control.base import Controller, ControlOutput
from hilbench.control.delay_estimator import DelayEstimator
from hilbench.control.model import ModelParams
from hilbench.control.predictive import PredictiveController, Strategy
from hilbench.control.registry import BUILTINS, CONTROLLERS, build_controller, make_controller
from hilbench.scenario.controller import adaptive_horizon

__all__ = [
    "BUILTINS",
    "CONTROLLERS",
    "ControlOutput",
    "Controller",
    "DelayEstimator",
    "ModelParams",
    "PredictiveController",
    "Strategy",
    "adaptive_horizon",
    "build_controller",
    "make_controller",
]
