"""A small, seeded, checkpointable particle swarm optimiser (global-best PSO, minimisation).

Per iteration t (Kennedy & Eberhart 1995, inertia weight of Shi & Eberhart 1998):

1. evaluate f at every particle position x_i (one batch: the caller may run it in parallel);
2. update the personal bests p_i and the global best g;
3. v_i <- w v_i + c1 r1 (p_i - x_i) + c2 r2 (g - x_i), r1, r2 ~ U(0, 1) per component,
   clamped to +- ``v_max_frac`` of each bound's width; x_i <- clip(x_i + v_i, lower, upper)
   (a component that hits a bound has its velocity zeroed).

Why our own (about 150 lines) and not a library: pyswarms, the usual choice, has had no
release since 2021 and draws from numpy's global random state; we need a seeded
``Generator`` whose state we can save and restore for a bit-identical ``--resume``.

The whole state (positions, velocities, bests, the generator's state, the history) is plain
JSON: Python writes floats with ``repr``, which reads back to the same bits, and PCG64's
state is a dict of integers. A run resumed from the checkpoint of iteration t therefore
continues exactly as the uninterrupted run would (given a deterministic objective).
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt

from hilbench.errors import ConfigError

__all__ = [
    "Objective",
    "PsoSettings",
    "PsoState",
    "init_swarm",
    "load_checkpoint",
    "pso_step",
    "save_checkpoint",
]

FloatArray = npt.NDArray[np.float64]
Objective = Callable[[FloatArray], FloatArray]
"""Maps positions (particles x dims) to fitness values (particles,); lower is better."""


@dataclass(frozen=True)
class PsoSettings:
    """Swarm settings (P Table 3: 1000 iterations, 100 particles, w 0.9, c1 = c2 = 1.2)."""

    particles: int = 8
    iterations: int = 5
    w: float = 0.9
    c1: float = 1.2
    c2: float = 1.2
    seed: int = 0
    v_max_frac: float = 0.2

    def __post_init__(self) -> None:
        if self.particles < 1:
            raise ConfigError(f"--particles: expected an integer >= 1, got {self.particles}")
        if self.iterations < 1:
            raise ConfigError(f"--iterations: expected an integer >= 1, got {self.iterations}")
        if self.seed < 0:
            raise ConfigError(f"--pso-seed: expected an integer >= 0, got {self.seed}")
        if not (0 < self.v_max_frac <= 1):
            raise ConfigError(f"PSO v_max_frac: expected (0, 1], got {self.v_max_frac}")

    def as_dict(self) -> dict[str, float | int]:
        return {
            "particles": self.particles,
            "w": self.w,
            "c1": self.c1,
            "c2": self.c2,
            "seed": self.seed,
            "v_max_frac": self.v_max_frac,
        }


@dataclass
class PsoState:
    """The swarm after ``iteration`` completed iterations (positions ready to evaluate next).

    ``history`` holds one entry per completed iteration: ``{"iteration", "best", "mean"}``
    (global-best fitness and the swarm's mean fitness of that iteration) plus whatever the
    caller adds under ``"info"``.
    """

    lower: FloatArray
    upper: FloatArray
    x: FloatArray
    v: FloatArray
    pbest_x: FloatArray
    pbest_f: FloatArray
    gbest_x: FloatArray
    gbest_f: float
    rng: np.random.Generator
    iteration: int = 0
    history: list[dict[str, object]] = field(default_factory=list)

    def to_json(self) -> dict[str, object]:
        return {
            "lower": self.lower.tolist(),
            "upper": self.upper.tolist(),
            "x": self.x.tolist(),
            "v": self.v.tolist(),
            "pbest_x": self.pbest_x.tolist(),
            "pbest_f": self.pbest_f.tolist(),
            "gbest_x": self.gbest_x.tolist(),
            "gbest_f": self.gbest_f,
            "rng_state": self.rng.bit_generator.state,
            "iteration": self.iteration,
            "history": self.history,
        }

    @classmethod
    def from_json(cls, doc: dict[str, object]) -> PsoState:
        def arr(key: str) -> FloatArray:
            return np.asarray(doc[key], dtype=np.float64)

        rng = np.random.Generator(np.random.PCG64())
        rng.bit_generator.state = doc["rng_state"]  # type: ignore[assignment]
        gf = doc["gbest_f"]
        it = doc["iteration"]
        hist = doc["history"]
        if not isinstance(gf, int | float) or not isinstance(it, int) or not isinstance(hist, list):
            raise ConfigError("PSO checkpoint: malformed gbest_f / iteration / history")
        return cls(
            lower=arr("lower"),
            upper=arr("upper"),
            x=arr("x"),
            v=arr("v"),
            pbest_x=arr("pbest_x"),
            pbest_f=arr("pbest_f"),
            gbest_x=arr("gbest_x"),
            gbest_f=float(gf),
            rng=rng,
            iteration=it,
            history=hist,
        )


def init_swarm(
    settings: PsoSettings,
    lower: Sequence[float],
    upper: Sequence[float],
    *,
    start: Sequence[float] | None = None,
) -> PsoState:
    """Positions uniform in the box (particle 0 at ``start`` when given), velocities uniform
    in +- v_max, nothing evaluated yet (bests +inf)."""
    lo = np.asarray(lower, dtype=np.float64)
    hi = np.asarray(upper, dtype=np.float64)
    if lo.shape != hi.shape or lo.ndim != 1 or not np.all(lo < hi):
        raise ConfigError("PSO bounds: expected lower < upper, same length")
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(settings.seed)))
    p, d = settings.particles, lo.size
    x = lo + (hi - lo) * rng.random((p, d))
    if start is not None:
        s = np.asarray(start, dtype=np.float64)
        if s.shape != lo.shape:
            raise ConfigError("PSO start: expected one value per dimension")
        x[0] = np.clip(s, lo, hi)
    vmax = settings.v_max_frac * (hi - lo)
    v = vmax * (2.0 * rng.random((p, d)) - 1.0)
    return PsoState(
        lower=lo,
        upper=hi,
        x=x,
        v=v,
        pbest_x=x.copy(),
        pbest_f=np.full(p, np.inf),
        gbest_x=x[0].copy(),
        gbest_f=float("inf"),
        rng=rng,
    )


def pso_step(
    state: PsoState,
    settings: PsoSettings,
    objective: Objective,
    *,
    info: Callable[[FloatArray], dict[str, object]] | None = None,
) -> PsoState:
    """One iteration in place (evaluate, update bests, move); returns ``state``.

    ``info(f)`` may add details of the iteration to its history entry.
    """
    f = np.asarray(objective(state.x), dtype=np.float64)
    if f.shape != (state.x.shape[0],):
        raise ConfigError("PSO objective: expected one fitness value per particle")
    f = np.where(np.isfinite(f), f, np.inf)
    better = f < state.pbest_f
    state.pbest_f = np.where(better, f, state.pbest_f)
    state.pbest_x = np.where(better[:, None], state.x, state.pbest_x)
    i = int(np.argmin(state.pbest_f))
    if state.pbest_f[i] < state.gbest_f:
        state.gbest_f = float(state.pbest_f[i])
        state.gbest_x = state.pbest_x[i].copy()
    finite = f[np.isfinite(f)]
    entry: dict[str, object] = {
        "iteration": state.iteration + 1,
        "best": state.gbest_f,
        "mean": float(finite.mean()) if finite.size else None,
    }
    if info is not None:
        entry["info"] = info(f)
    state.history.append(entry)
    r1 = state.rng.random(state.x.shape)
    r2 = state.rng.random(state.x.shape)
    v = (
        settings.w * state.v
        + settings.c1 * r1 * (state.pbest_x - state.x)
        + settings.c2 * r2 * (state.gbest_x[None, :] - state.x)
    )
    vmax = settings.v_max_frac * (state.upper - state.lower)
    v = np.clip(v, -vmax, vmax)
    x = state.x + v
    hit = (x < state.lower) | (x > state.upper)
    state.x = np.clip(x, state.lower, state.upper)
    state.v = np.where(hit, 0.0, v)
    state.iteration += 1
    return state


def save_checkpoint(path: Path, state: PsoState, meta: dict[str, object]) -> None:
    """Write ``{"meta", "state"}`` as JSON atomically (temporary file, then rename)."""
    doc = {"kind": "hilbench.tune-checkpoint", "version": 1, "meta": meta, "state": state.to_json()}
    text = json.dumps(doc, indent=1, allow_nan=True)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    done = False
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text + "\n")
        os.replace(tmp, path)
        done = True
    finally:
        if not done:
            Path(tmp).unlink(missing_ok=True)


def load_checkpoint(path: Path) -> tuple[dict[str, object], PsoState]:
    """Read a checkpoint written by :func:`save_checkpoint`: (meta, state)."""
    from hilbench.limits import read_text_input

    if not path.exists():
        raise ConfigError(f"--resume: checkpoint {path} does not exist")
    try:
        doc = json.loads(read_text_input(path, "tune checkpoint"))
    except json.JSONDecodeError as exc:
        raise ConfigError(f"--resume: cannot read checkpoint {path}: {exc}") from None
    if not isinstance(doc, dict) or doc.get("kind") != "hilbench.tune-checkpoint":
        raise ConfigError(f"--resume: {path} is not a hilbench tune checkpoint")
    meta, state = doc.get("meta"), doc.get("state")
    if not isinstance(meta, dict) or not isinstance(state, dict):
        raise ConfigError(f"--resume: {path}: malformed checkpoint")
    try:
        swarm = PsoState.from_json(state)
    except (KeyError, TypeError, ValueError) as exc:
        what = f"no {exc}" if isinstance(exc, KeyError) else one_line_error(exc)
        raise ConfigError(f"--resume: {path}: malformed checkpoint state ({what})") from None
    n, d = swarm.x.shape if swarm.x.ndim == 2 else (0, 0)
    shapes = {
        "lower": (d,),
        "upper": (d,),
        "v": (n, d),
        "pbest_x": (n, d),
        "pbest_f": (n,),
        "gbest_x": (d,),
    }
    bad = [k for k, shp in shapes.items() if getattr(swarm, k).shape != shp]
    if n == 0 or d == 0 or bad:
        raise ConfigError(
            f"--resume: {path}: malformed checkpoint state (swarm arrays of inconsistent shape: "
            f"{', '.join(bad) or 'x'})"
        )
    return meta, swarm


def one_line_error(exc: BaseException) -> str:
    """An exception's message on one line."""
    return " ".join(str(exc).split()) or type(exc).__name__
