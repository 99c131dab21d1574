"""A scenario's ``delay`` section made into a sampler: the kinds, their defaults from the peak.

Parameters left out default from the peak (docs/track-and-delay.md); a parameter the kind does
not use is an error rather than silently ignored.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

from hilbench.delay.distributions import (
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
from hilbench.errors import ConfigError
from hilbench.scenario.model import DelayConfig

__all__ = ["SamplerFactory", "make_sampler", "sampler_kinds"]


_PARAM_FIELDS = ("mean_s", "std_s", "low_s", "high_s", "scale_s", "value_s", "trace_file")
_USES: dict[str, tuple[str, ...]] = {
    "none": (),
    "constant": ("value_s",),
    "gaussian": ("mean_s", "std_s"),
    "uniform": ("low_s", "high_s"),
    "exponential": ("scale_s",),
    "rayleigh": ("scale_s",),
    "trace": ("trace_file",),
}


def _need(value: float | None, peak: float | None, share: float, field: str) -> float:
    """The configured value, or ``share`` x peak when it is left out."""
    if value is not None:
        return value
    if peak is None:
        raise ConfigError(f"delay.{field}: expected a value, or a peak to default it from")
    return share * peak


def _none(cfg: DelayConfig, peak: float | None, base_dir: Path | None) -> DelaySampler:
    return NoDelay()


def _constant(cfg: DelayConfig, peak: float | None, base_dir: Path | None) -> DelaySampler:
    return ConstantDelay(_need(cfg.value_s, None, 0.0, "value_s"), peak, cfg.clip)


def _gaussian(cfg: DelayConfig, peak: float | None, base_dir: Path | None) -> DelaySampler:
    return GaussianDelay(
        _need(cfg.mean_s, peak, 0.5, "mean_s"),
        _need(cfg.std_s, peak, 1 / 6, "std_s"),
        peak,
        cfg.clip,
    )


def _uniform(cfg: DelayConfig, peak: float | None, base_dir: Path | None) -> DelaySampler:
    low = 0.0 if cfg.low_s is None else cfg.low_s
    return UniformDelay(low, _need(cfg.high_s, peak, 1.0, "high_s"), peak, cfg.clip)


def _exponential(cfg: DelayConfig, peak: float | None, base_dir: Path | None) -> DelaySampler:
    return ExponentialDelay(_need(cfg.scale_s, peak, 1 / 3, "scale_s"), peak, cfg.clip)


def _rayleigh(cfg: DelayConfig, peak: float | None, base_dir: Path | None) -> DelaySampler:
    return RayleighDelay(_need(cfg.scale_s, peak, 1 / 3, "scale_s"), peak, cfg.clip)


def _trace(
    cfg: DelayConfig, peak: float | None, base_dir: Path | None, ts: float | None = None
) -> DelaySampler:
    if not cfg.trace_file:
        raise ConfigError("delay.trace_file: expected a file name for kind 'trace'")
    path = Path(cfg.trace_file)
    if not path.is_absolute() and base_dir is not None:
        path = base_dir / path
    return TraceDelay(load_trace(path, ts), peak, cfg.clip, source=str(path))


SamplerFactory = Callable[[DelayConfig, float | None, Path | None], DelaySampler]
"""(config, peak in s or None, base directory of relative trace files) -> sampler."""

_REGISTRY: dict[str, SamplerFactory] = {
    "none": _none,
    "constant": _constant,
    "gaussian": _gaussian,
    "uniform": _uniform,
    "exponential": _exponential,
    "rayleigh": _rayleigh,
    "trace": _trace,
}


def sampler_kinds() -> tuple[str, ...]:
    """The registered delay kinds, sorted."""
    return tuple(sorted(_REGISTRY))


def make_sampler(cfg: DelayConfig, *, ts: float, base_dir: Path | None) -> DelaySampler:
    """The delay sampler of a scenario (``ts``: the sample period in s, for ``peak_ts``).

    Parameters left out default from the peak (gaussian mean peak/2, std peak/6; uniform
    [0, peak]; exponential and rayleigh scale peak/3); a parameter the kind does not use is
    an error rather than silently ignored.  Relative trace files are read from ``base_dir``
    (the scenario's directory), or the working directory when it is None.
    """
    if not (math.isfinite(ts) and ts > 0):
        raise ConfigError(f"ts: expected a sample period > 0 s, got {ts}")
    factory = _REGISTRY.get(cfg.kind)
    if factory is None:
        raise ConfigError(
            f"delay.kind: expected one of {', '.join(sampler_kinds())}, got {cfg.kind!r}"
        )
    uses = _USES.get(cfg.kind)
    if uses is not None:
        for field in _PARAM_FIELDS:
            if field not in uses and getattr(cfg, field) is not None:
                used = ", ".join(uses) if uses else "no parameters"
                raise ConfigError(f"delay.{field}: not used by kind '{cfg.kind}' (it uses {used})")
    if factory is _trace:  # a timed trace is resampled at Ts
        return _trace(cfg, cfg.peak(ts), base_dir, ts)
    return factory(cfg, cfg.peak(ts), base_dir)
