"""Plugins for the tests: a well-behaved one and one that misbehaves on chosen steps.

``faulty`` wraps the built-in Stanley and, on every step k with k % every == every - 1, does
the fault of ``mode`` (``raise``, ``nan``, ``inf``, ``range``, ``slow``, ``none``; ``cycle``:
raise, nan, range, slow in turn).  ``faulted`` lists the steps it misbehaved on, by kind, so
a test checks the guard's counts against the truth.
"""

from __future__ import annotations

import math
import time
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from hilbench.control.baselines import Stanley, StanleyParams
from hilbench.control.plugin import ControllerContext

KIND = {"raise": "raised", "nan": "non_finite", "inf": "non_finite", "range": "out_of_range"}
CYCLE = ("raise", "nan", "range", "slow")


class FaultyParams(BaseModel):
    model_config = ConfigDict(extra="forbid")

    mode: Literal["raise", "nan", "inf", "range", "slow", "none", "cycle"] = "none"
    every: int = Field(5, ge=1)
    sleep_ts: float = Field(1.5, gt=0)  # a slow step takes this many Ts
    burn: bool = True  # slow by computing (CPU time); false: by sleeping (wall time only)


class Faulty:
    def __init__(self, ctx: ControllerContext, p: FaultyParams) -> None:
        self.inner = Stanley(ctx, StanleyParams.model_validate({}))
        self.p = p
        self.ts = ctx.ts
        self.k = 0
        self.faulted: dict[str, list[int]] = {}

    def reset(self) -> None:
        self.inner.reset()
        self.k = 0

    def step(self, state: Any, feedback: Any) -> float:
        k, p = self.k, self.p
        self.k += 1
        out = self.inner.step(state, feedback).delta
        if p.mode == "none" or k % p.every != p.every - 1:
            return out
        mode = CYCLE[(k // p.every) % len(CYCLE)] if p.mode == "cycle" else p.mode
        self.faulted.setdefault(mode, []).append(k)
        if mode == "raise":
            raise RuntimeError(f"plugin bug at step {k}")
        if mode == "nan":
            return math.nan
        if mode == "inf":
            return -math.inf
        if mode == "range":
            return 3.0  # rad: beyond any u_max
        if p.burn:  # CPU time: what the guard's default clock measures
            t_end = time.thread_time() + p.sleep_ts * self.ts
            while time.thread_time() < t_end:
                pass
        else:
            time.sleep(p.sleep_ts * self.ts)
        return out


def faulty(ctx: ControllerContext) -> Faulty:
    return Faulty(ctx, ctx.parse_params(FaultyParams))


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")
    gain: float = Field(1.0, gt=0)


def strict(ctx: ControllerContext) -> Faulty:
    """Validates params itself with pydantic (the error must reach the user as one line)."""
    _Strict.model_validate(dict(ctx.params))
    return Faulty(ctx, FaultyParams.model_validate({}))


def not_a_controller(ctx: ControllerContext) -> object:
    return 42


NOT_CALLABLE = 3
