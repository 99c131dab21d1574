"""hilbench.delay: the pure delay path (distributions, SBW clock and mailbox, value types)."""

from hilbench.delay.clock import TIME_TOL_S, SbwClock
from hilbench.delay.distributions import (
    ClipMode,
    ConstantDelay,
    DelaySampler,
    ExponentialDelay,
    GaussianDelay,
    NoDelay,
    RayleighDelay,
    TraceDelay,
    UniformDelay,
    load_trace,
)
from hilbench.delay.factory import SamplerFactory, make_sampler, sampler_kinds
from hilbench.delay.mailbox import MailboxPolicy, SbwMailbox
from hilbench.delay.types import ArrivalReport, Command, DelayFeedback, Latch, LatchReport

__all__ = [
    "TIME_TOL_S",
    "ArrivalReport",
    "ClipMode",
    "Command",
    "ConstantDelay",
    "DelayFeedback",
    "DelaySampler",
    "ExponentialDelay",
    "GaussianDelay",
    "Latch",
    "LatchReport",
    "MailboxPolicy",
    "NoDelay",
    "RayleighDelay",
    "SamplerFactory",
    "SbwClock",
    "SbwMailbox",
    "TraceDelay",
    "UniformDelay",
    "load_trace",
    "make_sampler",
    "sampler_kinds",
]
