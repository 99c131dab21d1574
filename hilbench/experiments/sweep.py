"""``hilbench sweep``: a parameter study described by a small YAML file.

```yaml
scenario: ../paper-dlc-120.yaml     # relative to this file
overrides: {controller.kind: mpc}   # applied to every run (optional)
grid:                               # cartesian product of every listed axis
  controller.np: [10, 20, 30]
zip:                                # one more axis whose lists advance together
  speed_kmh: [60, 120]
  delay.peak_ts: [1, 3]
random:                             # or: random samples instead of grid/zip
  speed_kmh: {low: 60, high: 120}   # uniform; integer: true, log: true optional
samples: 20                         # number of random samples (with random)
seed: 0                             # seed of the random sampler
link:                               # values that follow another parameter
  controller.nc: {from: controller.np, scale: 0.25, round: true}
replicates: 1                       # seeds per point: scenario seed + 0 .. replicates-1
```

A link computes ``value = scale * source + offset``, rounded with Python's ``round`` (half to
even, the rule of Eq. 7's ``Nc = round(Np / n)``) when ``round: true``. Every dotted path is
checked against the scenario model when the runs are validated (each run's scenario is loaded
before any run starts), so a typo fails at once with the file, the field and what was expected.
"""

from __future__ import annotations

import itertools
import math
import os
import stat
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from hilbench.errors import ScenarioError
from hilbench.experiments.executors import Executor, run_rows
from hilbench.experiments.results import write_csv, write_json
from hilbench.experiments.tasks import (
    RunFunction,
    RunRecord,
    RunTask,
    load_task_scenario,
    validate_task,
)
from hilbench.limits import RUNS

__all__ = [
    "MAX_RUNS",
    "LinkSpec",
    "RangeSpec",
    "SweepFile",
    "SweepRun",
    "expand_sweep",
    "load_sweep",
]

MAX_RUNS = 10000
"""Most runs one sweep file may expand to."""
_MAX_BYTES = 256 * 1024
Scalar = bool | int | float | str


class _Frozen(BaseModel):
    model_config = ConfigDict(
        extra="forbid", frozen=True, allow_inf_nan=False, populate_by_name=True
    )


class RangeSpec(_Frozen):
    """A random axis: uniform on [low, high] (log-uniform with ``log``; integers inclusive)."""

    low: float
    high: float
    integer: bool = False
    log: bool = False

    @model_validator(mode="after")
    def _check(self) -> RangeSpec:
        if not self.low < self.high:
            raise ValueError("low must be below high")
        if self.log and self.low <= 0:
            raise ValueError("log needs low > 0")
        if not math.isfinite(self.high - self.low):
            raise ValueError("high - low must be a finite number (the range overflows)")
        if self.integer and math.ceil(self.low) > math.floor(self.high):
            raise ValueError("an integer range must hold an integer")
        return self


class LinkSpec(_Frozen):
    """``value = scale * <from> + offset``, optionally rounded to an integer."""

    source: str = Field(alias="from")
    scale: float = 1.0
    offset: float = 0.0
    round: bool = False


class SweepFile(_Frozen):
    """A sweep file (see the module docstring)."""

    name: str | None = None
    scenario: str
    overrides: dict[str, Scalar] = Field(default_factory=dict)
    grid: dict[str, Annotated[list[Scalar], Field(min_length=1)]] = Field(default_factory=dict)
    zipped: dict[str, Annotated[list[Scalar], Field(min_length=1)]] = Field(
        default_factory=dict, alias="zip"
    )
    random: dict[str, RangeSpec] = Field(default_factory=dict)
    samples: Annotated[int, Field(ge=1, le=MAX_RUNS)] | None = None
    seed: Annotated[int, Field(ge=0)] = 0
    link: dict[str, LinkSpec] = Field(default_factory=dict)
    replicates: Annotated[int, Field(ge=1, le=1000)] = 1

    @model_validator(mode="after")
    def _check(self) -> SweepFile:
        if self.random and (self.grid or self.zipped):
            raise ValueError("give grid/zip or random, not both")
        if not (self.random or self.grid or self.zipped):
            raise ValueError("give at least one of grid, zip or random")
        if self.random and self.samples is None:
            raise ValueError("random needs samples")
        if self.samples is not None and not self.random:
            raise ValueError("samples is only used with random")
        if len({len(v) for v in self.zipped.values()}) > 1:
            raise ValueError("every list under zip must have the same length")
        swept = self.swept()
        seen: set[str] = set()
        for group in (self.grid, self.zipped, self.random, self.link, self.overrides):
            dup = seen & set(group)
            if dup:
                raise ValueError(
                    f"{sorted(dup)[0]} is given twice (grid/zip/random/link/overrides)"
                )
            seen |= set(group)
        for target, ln in self.link.items():
            if ln.source not in swept and ln.source not in self.overrides:
                raise ValueError(f"link {target}: 'from' {ln.source!r} is neither swept nor set")
        if "seed" in swept and self.replicates > 1:
            raise ValueError("seed is swept: leave replicates at 1")
        return self

    def swept(self) -> list[str]:
        return [*self.grid, *self.zipped, *self.random]

    def count(self) -> int:
        """Points of the sweep, counted from the axes without building one."""
        if self.random:
            return self.samples or 0
        n = math.prod(len(vs) for vs in self.grid.values())
        if self.zipped:
            n *= len(next(iter(self.zipped.values())))
        return n

    def points(self) -> list[dict[str, Scalar]]:
        """The swept values of every point, before links."""
        if self.random:
            rng = np.random.default_rng(self.seed)
            pts: list[dict[str, Scalar]] = []
            for _ in range(self.samples or 0):
                p: dict[str, Scalar] = {}
                for key, r in self.random.items():
                    if r.integer:
                        p[key] = int(rng.integers(math.ceil(r.low), math.floor(r.high) + 1))
                    elif r.log:
                        p[key] = float(math.exp(rng.uniform(math.log(r.low), math.log(r.high))))
                    else:
                        p[key] = float(rng.uniform(r.low, r.high))
                pts.append(p)
            return pts
        axes: list[list[dict[str, Scalar]]] = [[{k: v} for v in vs] for k, vs in self.grid.items()]
        if self.zipped:
            n = len(next(iter(self.zipped.values())))
            axes.append([{k: vs[i] for k, vs in self.zipped.items()} for i in range(n)])
        return [
            {k: v for part in combo for k, v in part.items()} for combo in itertools.product(*axes)
        ]

    def linked(self, point: Mapping[str, Scalar]) -> dict[str, Scalar]:
        out: dict[str, Scalar] = {}
        for target, ln in self.link.items():
            src = point.get(ln.source, self.overrides.get(ln.source))
            if isinstance(src, bool) or not isinstance(src, int | float):
                raise ValueError(f"link {target}: {ln.source} = {src!r} is not a number")
            v = ln.scale * src + ln.offset
            if not math.isfinite(v):
                raise ValueError(f"link {target}: {ln.scale} * {src} + {ln.offset} overflows")
            out[target] = round(v) if ln.round else v
        return out


@dataclass(frozen=True)
class SweepRun:
    """One run of a sweep: its parameter values (swept + linked), seed and task."""

    params: dict[str, Scalar]
    seed: int
    task: RunTask

    def labels(self) -> dict[str, object]:
        return {"index": self.task.index, "seed": self.seed, **self.params}


def _read_yaml(path: Path) -> object:
    try:
        st = os.stat(path)
    except OSError as exc:
        raise ScenarioError(
            str(path), "<file>", f"expected a readable sweep file, got {exc.strerror}"
        ) from None
    if not stat.S_ISREG(st.st_mode):  # a FIFO would block the read forever
        raise ScenarioError(str(path), "<file>", "expected a regular file (a sweep YAML)")
    if st.st_size > _MAX_BYTES:
        raise ScenarioError(str(path), "<file>", f"expected at most {_MAX_BYTES} bytes")
    try:
        with path.open("rb") as fh:
            raw = fh.read(_MAX_BYTES + 1)
    except OSError as exc:
        raise ScenarioError(
            str(path), "<file>", f"expected a readable sweep file, got {exc.strerror}"
        ) from None
    if len(raw) > _MAX_BYTES:
        raise ScenarioError(str(path), "<file>", f"expected at most {_MAX_BYTES} bytes")
    try:
        return yaml.safe_load(raw.decode("utf-8"))
    except (UnicodeDecodeError, yaml.YAMLError) as exc:
        msg = " ".join(str(exc).split())
        raise ScenarioError(str(path), "<top-level>", f"expected valid YAML, got {msg}") from None


def load_sweep(path: Path) -> SweepFile:
    """Read and validate a sweep file (ScenarioError naming the file and field on failure)."""
    data = _read_yaml(path)
    if not isinstance(data, dict):
        raise ScenarioError(
            str(path), "<top-level>", "expected a mapping with scenario and grid/random"
        )
    try:
        return SweepFile.model_validate(data, strict=True)
    except ValidationError as exc:
        err = exc.errors(include_url=False)[0]
        field = ".".join(str(p) for p in err["loc"]) or "<top-level>"
        msg = err["msg"].removeprefix("Value error, ")
        given = err.get("input")
        shown = (
            "" if isinstance(given, dict | list) or err["type"] == "missing" else f", got {given!r}"
        )
        raise ScenarioError(
            str(path), field, f"expected {msg[0].lower()}{msg[1:]}{shown}"
        ) from None


def expand_sweep(
    sweep: SweepFile,
    sweep_path: Path,
    *,
    runs_dir: Path | None = None,
    include_timing: bool = True,
    validate: bool = True,
) -> list[SweepRun]:
    """Every run of the sweep; each one's scenario is loaded and checked when ``validate``."""
    scenario = (sweep_path.parent / sweep.scenario).resolve()
    base = RunTask(index=0, scenario_path=str(scenario), overrides=tuple(sweep.overrides.items()))
    try:
        base_seed = load_task_scenario(base).seed
    except ScenarioError as exc:
        raise ScenarioError(
            str(sweep_path), "scenario", f"expected a valid scenario: {exc}"
        ) from None
    # counted before a single point is built (a 1e12-point grid must not be built first)
    RUNS.check(
        sweep.count() * sweep.replicates,
        f"{sweep_path}: grid x zip (or samples) x replicates",
        "or sweep fewer values",
    )
    points = sweep.points()
    runs: list[SweepRun] = []
    for point in points:
        try:
            params = {**point, **sweep.linked(point)}
        except ValueError as exc:
            raise ScenarioError(str(sweep_path), "link", f"expected numbers: {exc}") from None
        for r in range(sweep.replicates):
            idx = len(runs)
            seed = int(params["seed"]) if "seed" in params else base_seed + r
            ov = {**sweep.overrides, **params}
            if sweep.replicates > 1:
                ov["seed"] = seed
            task = RunTask(
                index=idx,
                scenario_path=str(scenario),
                overrides=tuple(ov.items()),
                out_dir=None if runs_dir is None else str(runs_dir / f"run-{idx:04d}"),
                include_timing=include_timing,
            )
            if validate:
                try:
                    validate_task(task)
                except ScenarioError as exc:
                    raise ScenarioError(
                        str(sweep_path), exc.field, f"{exc.expected} (run {idx}: {params})"
                    ) from None
            runs.append(SweepRun(dict(params), seed, task))
    return runs


@dataclass(frozen=True)
class SweepResult:
    """The sweep's runs (labels + metrics, by index) and where the files went."""

    sweep: str
    scenario: str
    params: list[str]
    runs: list[dict[str, object]]
    out_dir: Path


def run_sweep(
    sweep: SweepFile,
    sweep_path: Path,
    runs: list[SweepRun],
    *,
    out_dir: Path,
    executor: Executor,
    run_fn: RunFunction,
    on_record: Callable[[RunRecord], None] | None = None,
    sets: Sequence[str] = (),
) -> SweepResult:
    """Run every point; write ``results.json`` (every run's metrics) and ``results.csv``
    (one row per run: index, seed, the parameter values, the key metrics).  ``sets``: the
    command line's ``--set PATH=VALUE`` (already in ``sweep.overrides``), recorded in meta."""
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = run_rows(run_fn, runs, executor, out_dir, on_record=on_record)
    params = list(dict.fromkeys(k for r in runs for k in r.params))
    scenario = runs[0].task.scenario_path if runs else sweep.scenario
    res = SweepResult(str(sweep_path), scenario, params, rows, out_dir)
    doc: dict[str, object] = {
        "kind": "hilbench.sweep",
        "version": 1,
        "meta": {
            "sweep": str(sweep_path),
            "name": sweep.name,
            "scenario": scenario,
            "params": params,
            "definition": sweep.model_dump(by_alias=True, exclude_defaults=True),
            "executor": executor.name,
            "set": list(sets),
        },
        "runs": rows,
    }
    write_json(out_dir / "results.json", doc)
    write_csv(out_dir / "results.csv", rows, ["index", "seed", *params, "steps"])
    return res
