"""The scenario reference (``docs/scenario-reference.md``), generated from the pydantic models.

For every field of :class:`~hilbench.scenario.model.Scenario` and its nested blocks: the dotted
path, the type, the unit, the default, the allowed range and the field's description; for
every block, its class docstring.  ``scripts/gen_scenario_reference.py`` writes the file (and
``--check`` compares it); a test fails when the committed file is out of date.

* **Unit** from the name suffix (:data:`UNIT_SUFFIXES`, longest match first: ``_rad_per_s`` is
  rad/s, ``_s`` is s), else from a trailing ``[unit]`` in the field's description, else ``-``.
* **Range** from the ``Field`` constraints (annotated-types ``Gt``/``Ge``/``Lt``/``Le``, also
  inside ``X | None``): ``[a, b]`` inclusive, ``(a, b]`` exclusive below, ``> a`` one-sided.
  Cross-field rules (``nc <= np`` ...) are model validators: their docstrings are listed
  under the block when they have one.
"""

from __future__ import annotations

import inspect
import re
import types
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, Union

import annotated_types as at
from pydantic import BaseModel
from pydantic.fields import FieldInfo

from hilbench.scenario.model import Scenario

__all__ = [
    "REFERENCE_DOC",
    "UNIT_SUFFIXES",
    "Block",
    "FieldRow",
    "collect_blocks",
    "render_scenario_reference",
    "unit_of",
]

#: The committed reference file.
REFERENCE_DOC = Path(__file__).resolve().parents[2] / "docs" / "scenario-reference.md"

#: Field-name suffix -> unit, tried longest first.
UNIT_SUFFIXES: dict[str, str] = {
    "_rad_per_s": "rad/s",
    "_n_per_rad": "N/rad",
    "_per_m": "1/m",
    "_kgm2": "kg m^2",
    "_steps": "sample periods Ts",
    "_kmh": "km/h",
    "_mps": "m/s",
    "_deg": "deg",
    "_rad": "rad",
    "_kg": "kg",
    "_ms": "ms",
    "_hz": "Hz",
    "_ts": "multiples of Ts",
    "_g": "g (9.81 m/s^2)",
    "_m": "m",
    "_s": "s",
}

_DESC_UNIT = re.compile(r"\[([^\]]+)\]\s*$")
_GENERATOR = "scripts/gen_scenario_reference.py"


@dataclass(frozen=True, slots=True)
class FieldRow:
    """One table row: every cell already rendered as Markdown."""

    path: str
    type: str
    unit: str
    default: str
    range: str
    description: str


@dataclass(frozen=True, slots=True)
class Block:
    """One model: its dotted path (``""`` for the top level), docstring, rules and rows."""

    path: str
    model: type[BaseModel]
    doc: str
    rules: tuple[str, ...]
    rows: tuple[FieldRow, ...]

    @property
    def anchor(self) -> str:
        """HTML anchor of the block's section."""
        return _anchor(self.path)


def _anchor(path: str) -> str:
    return "top-level" if not path else path.replace(".", "-").replace("_", "-")


def unit_of(name: str, description: str | None = None) -> str:
    """Unit of field ``name`` (suffix table, then a trailing ``[unit]`` in the description)."""
    for suffix in sorted(UNIT_SUFFIXES, key=len, reverse=True):
        if name.endswith(suffix):
            return UNIT_SUFFIXES[suffix]
    match = _DESC_UNIT.search(description or "")
    return match.group(1) if match else "-"


def _md(text: str) -> str:
    """RST-ish docstring text as Markdown (double backticks -> single) for a table cell."""
    return text.replace("``", "`").replace("|", "\\|").replace("\n", " ")


def _number(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.1f}" if value.is_integer() and abs(value) < 1e15 else f"{value:.12g}"
    return str(value)


def _bound(value: object) -> str:
    return f"{value:.12g}" if isinstance(value, float) else str(value)


def _is_model(tp: object) -> bool:
    return isinstance(tp, type) and issubclass(tp, BaseModel)


def _split(annotation: Any) -> tuple[Any, bool, list[object]]:
    """(base type, nullable, constraint objects) of a field annotation."""
    nullable = False
    meta: list[object] = []
    origin = typing.get_origin(annotation)
    if origin in (Union, types.UnionType):
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        nullable = len(args) < len(typing.get_args(annotation))
        if len(args) == 1:
            annotation = args[0]
        else:  # e.g. a bounded float or the literal `auto`: the bounds are the float's
            parts = []
            for arg in args:
                base = arg
                if typing.get_origin(arg) is typing.Annotated:
                    base, *extra = typing.get_args(arg)
                    for item in extra:
                        meta.extend(item.metadata if isinstance(item, FieldInfo) else [item])
                parts.append(base)
            return Union[tuple(parts)], nullable, meta  # noqa: UP007
    if typing.get_origin(annotation) is typing.Annotated:
        annotation, *extra = typing.get_args(annotation)
        for item in extra:
            meta.extend(item.metadata if isinstance(item, FieldInfo) else [item])
    return annotation, nullable, meta


def _type_text(tp: Any, nullable: bool, blocks: dict[type[BaseModel], str]) -> str:
    if typing.get_origin(tp) in (Union, types.UnionType):
        text = " or ".join(_type_text(a, False, blocks) for a in typing.get_args(tp))
    elif typing.get_origin(tp) is Literal:
        text = "one of " + ", ".join(f"`{v}`" for v in typing.get_args(tp))
    elif _is_model(tp):
        text = f"block [{tp.__name__}](#{_anchor(blocks.get(tp, ''))})"
    elif isinstance(tp, type):
        text = tp.__name__
    else:
        text = _md(str(tp).replace("typing.", ""))
    return f"{text} or `null`" if nullable else text


def _range_text(meta: list[object]) -> str:
    lo: object = None
    hi: object = None
    lo_open = hi_open = False
    for c in meta:
        if isinstance(c, at.Gt):
            lo, lo_open = c.gt, True
        elif isinstance(c, at.Ge):
            lo, lo_open = c.ge, False
        elif isinstance(c, at.Lt):
            hi, hi_open = c.lt, True
        elif isinstance(c, at.Le):
            hi, hi_open = c.le, False
    if lo is not None and hi is not None:
        return f"{'(' if lo_open else '['}{_bound(lo)}, {_bound(hi)}{')' if hi_open else ']'}"
    if lo is not None:
        return f"{'>' if lo_open else '>='} {_bound(lo)}"
    if hi is not None:
        return f"{'<' if hi_open else '<='} {_bound(hi)}"
    return ""


def _default_text(info: FieldInfo) -> str:
    value = info.get_default(call_default_factory=True)
    if isinstance(value, BaseModel):
        return "(block)"
    if value is None:
        return "`null`"
    if isinstance(value, str):
        return f'`"{value}"`'
    return f"`{_number(value)}`"


def _rules(model: type[BaseModel]) -> tuple[str, ...]:
    decorators = model.__pydantic_decorators__.model_validators.values()
    docs = (inspect.getdoc(d.func) for d in decorators)
    return tuple(_md(d) for d in docs if d)


def collect_blocks(model: type[BaseModel] = Scenario) -> list[Block]:
    """Every block of ``model`` (depth first, model order) with its rendered rows."""
    paths: dict[type[BaseModel], str] = {}
    order: list[tuple[str, type[BaseModel]]] = []

    def visit(path: str, m: type[BaseModel]) -> None:
        paths.setdefault(m, path)
        order.append((path, m))
        for name, info in m.model_fields.items():
            tp, _, _ = _split(info.annotation)
            if _is_model(tp):
                visit(f"{path}.{name}" if path else name, tp)

    visit("", model)
    blocks = []
    for path, m in order:
        rows = []
        for name, info in m.model_fields.items():
            tp, nullable, meta = _split(info.annotation)
            meta = [*info.metadata, *meta]
            desc = info.description or ""
            rows.append(
                FieldRow(
                    path=f"`{path}.{name}`" if path else f"`{name}`",
                    type=_type_text(tp, nullable, paths),
                    unit="-" if _is_model(tp) else unit_of(name, desc),
                    default=_default_text(info),
                    range=_range_text(meta),
                    description=_md(desc),
                )
            )
        doc = inspect.cleandoc(m.__dict__.get("__doc__") or "")
        blocks.append(Block(path, m, doc.replace("``", "`"), _rules(m), tuple(rows)))
    return blocks


_INTRO = """\
Every field of a scenario file, generated from the pydantic models in
`hilbench/scenario/model.py` by `{gen}` (run it after changing the model;
`{gen} --check` fails when this file is out of date, and so does a test).
How to write a scenario: [scenario.md](scenario.md); the machine-readable form:
`hilbench schema`.

* **field**: the dotted path, as in an override (`controller.np=30`).
* **unit**: from the name suffix (`_s` s, `_m` m, `_kmh` km/h, `_deg` deg, `_rad_per_s` rad/s,
  `_ts` multiples of the sample period Ts, `_steps` sample periods, ...); `-` dimensionless.
* **range**: from the field's constraints: `[a, b]` inclusive, `(a, b]` excludes a, `> a`
  one-sided; empty: any value of the type. Rules between fields are in each block's text.
* Every field has a default: a scenario writes only what it changes. Unknown keys are errors.
"""


#: Every wall-clock limit a bench run has left (docs/bench.md, "Wall-clock limits that
#: remain"): (limit, the field that sets it, what it bounds).  Defaults come from the model
#: (a scenario field) or from the constant named (a CLI option).
_LIMITS = (
    (
        "start-up of all nodes",
        "`hilbench run --ready-timeout`",
        "until every node said READY, while they make progress",
    ),
    (
        "no progress",
        "`bus.stall_s`",
        "a starting node whose CPU time stands still; a run in which no frame is logged and no "
        "node runs; a node that does not end after the plant's STOP; the recorder's drain when "
        "a sender outside the bench never falls silent",
    ),
    (
        "stop grace",
        "`bus.stop_grace_s`",
        "after a stop request, a node that neither runs nor uses CPU is killed",
    ),
    (
        "external VCU, start",
        "`bus.external_start_s`",
        "the plant's wait, before START, for the external VCU's first HB_VCU or VCU_TargetAngle",
    ),
    (
        "external VCU, per tick",
        "`bus.external_timeout_s`",
        "lockstep: the gateway's wait for the external VCU's CLK_Ack_VCU of one tick, from the "
        "plant's CLK_Tick SAMPLE",
    ),
    (
        "hung controller step",
        "`controller.guard.hang_s`",
        "a plugin step that does not return (sim and bench; null: no watchdog)",
    ),
    (
        "slow controller step",
        "`controller.guard.budget_ts`",
        "a plugin step over budget is counted and replaced (CPU time by default, "
        "`controller.guard.clock`: not the host's load)",
    ),
)


#: hilbench.nodes.readiness.READY_TIMEOUT_S and hilbench.nodes.recorder.DRAIN_QUIET_S (the
#: scenario layer does not import the nodes; a test holds them equal)
READY_TIMEOUT_S = 600.0
DRAIN_QUIET_S = 0.2


def _limits_section(blocks: list[Block]) -> list[str]:
    defaults = {r.path: r.default for b in blocks for r in b.rows}
    out = [
        "",
        '<a id="wall-clock-limits"></a>',
        "",
        "## Wall-clock limits",
        "",
        "Every wall-clock limit a bench run has left, its default and the field that raises it "
        '(each error names its field; why each exists: [bench.md](bench.md), "Wall-clock '
        "limits that remain\"). A realtime run's deadlines (`clock.dilation`) are the "
        "experiment itself, counted, never a reason to fail.",
        "",
        "| limit | default | set with | what it bounds |",
        "| --- | --- | --- | --- |",
    ]
    for limit, field, what in _LIMITS:
        if field.startswith("`hilbench run"):
            default = f"`{READY_TIMEOUT_S:g}` s"
        else:
            unit = " Ts" if field.endswith("_ts`") else " s"
            default = defaults[field] + unit
        out.append(f"| {limit} | {default} | {field} | {what} |")
    out += [
        "",
        "Two waits have no field, being no limit on the host's speed: a node process stopped "
        "(state `T`, SIGSTOP) for 1 s is reported as hung (load never stops a process), and "
        f"the recorder ends its drain once the bus has been quiet for {DRAIN_QUIET_S:g} s "
        "*after* every node process has ended (nothing of the bench can come later).",
    ]
    return out


def render_scenario_reference(model: type[BaseModel] = Scenario) -> str:
    """The Markdown text of ``docs/scenario-reference.md``."""
    blocks = collect_blocks(model)
    out = [
        "# Scenario reference",
        "",
        f"<!-- Generated by {_GENERATOR} from hilbench/scenario/model.py: do not edit. -->",
        "",
        _INTRO.format(gen=_GENERATOR),
        "## Blocks",
        "",
    ]
    for b in blocks:
        label = b.path or "top level"
        count = f"{len(b.rows)} field" + ("" if len(b.rows) == 1 else "s")
        out.append(f"* [`{label}`](#{b.anchor}) ({b.model.__name__}, {count})")
    out.append("* [Wall-clock limits](#wall-clock-limits): every one a bench run has left")
    for b in blocks:
        out += ["", f'<a id="{b.anchor}"></a>', ""]
        out.append(f"## `{b.path}` ({b.model.__name__})" if b.path else "## Top level (Scenario)")
        out.append("")
        if b.doc:
            out += [b.doc, ""]
        for rule in b.rules:
            out += [f"* Rule: {rule}"]
        if b.rules:
            out.append("")
        out.append("| field | type | unit | default | range | description |")
        out.append("| --- | --- | --- | --- | --- | --- |")
        for r in b.rows:
            cells = (r.path, r.type, r.unit, r.default, r.range, r.description)
            out.append("| " + " | ".join(cells) + " |")
    out += _limits_section(blocks)
    return "\n".join(out) + "\n"
