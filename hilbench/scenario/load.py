"""Load, check and dump scenario files.

Every failure raises exactly one :class:`~hilbench.errors.ScenarioError` whose message is one
line: ``FILE: FIELD.PATH: expected ..., got ...``.  Two pseudo field paths name problems that
belong to no field: ``<file>`` (cannot read the file) and ``<top-level>`` (the document as a
whole, or the cross-field check of :class:`Scenario` itself).

The YAML reader is a :class:`yaml.SafeLoader` subclass that is stricter still:

* size cap :data:`MAX_FILE_BYTES` (1 MiB) and nesting cap :data:`MAX_DEPTH`;
* no anchors, aliases or explicit tags (aliases are the "billion laughs" vector, and a
  scenario has no use for any of them);
* duplicate keys and non-string keys are errors;
* scalars resolve by the YAML 1.2 core schema: ``1e-6`` is a number, ``no``/``on`` are
  strings, ``010`` is a string (no octal), no dates, no sexagesimal, no ``<<`` merge keys;
* ``.inf`` / ``.nan`` are refused everywhere.

Validation is pydantic's *strict* mode: ``"120"`` is not a number, ``1.5`` is not an integer,
``1`` is not ``true``.
"""

from __future__ import annotations

import copy
import difflib
import math
import os
import re
import stat
from collections.abc import Iterator, Mapping
from pathlib import Path
from types import UnionType
from typing import Annotated, Any, Literal, Union, get_args, get_origin

import yaml
from pydantic import BaseModel, ValidationError
from pydantic.fields import FieldInfo
from pydantic_core import ErrorDetails

from hilbench.errors import ScenarioError
from hilbench.resources import SCENARIOS_DIR
from hilbench.scenario.model import Scenario
from hilbench.scenario.preview import warn_preview

__all__ = [
    "MAX_DEPTH",
    "MAX_FILE_BYTES",
    "MAX_NODES",
    "SCENARIOS_DIR",
    "dump_scenario",
    "format_override",
    "load_scenario",
    "parse_override",
    "resolve_fmu_file",
    "resolve_scenario_file",
    "resolve_trace_file",
    "resolve_waypoints_file",
    "scenario_from_text",
    "set_lines",
]

MAX_FILE_BYTES = 1024 * 1024
"""Largest scenario file accepted, bytes."""
MAX_DEPTH = 16
"""Deepest nesting of mappings/lists accepted (a scenario needs 3)."""
MAX_NODES = 10000
"""Most YAML nodes (keys, values, items) accepted (a full scenario has about 200); pure-Python
PyYAML needs about 20 us per node, so this caps the time spent on a hostile file."""

FILE = "<file>"
TOP = "<top-level>"
_MAX_SHOWN = 60

# ---------------------------------------------------------------- YAML: strict safe loader


class _FieldError(Exception):
    """Internal: a problem at a field path; turned into ScenarioError with the file name."""

    def __init__(self, field: str, expected: str, more: tuple[tuple[str, str], ...] = ()) -> None:
        super().__init__(expected)
        self.field = field
        self.expected = expected
        self.more = more


def _where(mark: Any) -> str:
    return f"line {mark.line + 1}, column {mark.column + 1}" if mark is not None else "?"


def _dotted(parts: tuple[str | int, ...] | list[str | int]) -> str:
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out or TOP


class _Loader(yaml.SafeLoader):
    """SafeLoader refusing aliases, anchors, tags and deep nesting; tracks the field path."""

    yaml_implicit_resolvers: dict[Any, Any] = {}  # noqa: RUF012 (PyYAML's class registry)

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self.path: list[str | int] = []
        self.depth = 0
        self.nodes = 0

    def compose_node(self, parent: yaml.Node | None, index: Any) -> yaml.Node | None:
        # PyYAML calls this with index None for a mapping key, the key node for its value,
        # and the position for a list item.
        elem: str | int | None = None
        if isinstance(parent, yaml.MappingNode) and index is not None:
            elem = index.value if isinstance(index, yaml.ScalarNode) else "?"
        elif isinstance(parent, yaml.SequenceNode):
            elem = int(index)
        here = _dotted(self.path if elem is None else [*self.path, elem])
        event: Any = self.peek_event()  # type: ignore[no-untyped-call]
        where = _where(event.start_mark)
        if isinstance(event, yaml.AliasEvent):
            raise _FieldError(
                here,
                "expected no YAML aliases (billion-laughs guard), got alias "
                f"*{event.anchor} at {where}",
            )
        if getattr(event, "anchor", None) is not None:
            raise _FieldError(here, f"expected no YAML anchors, got &{event.anchor} at {where}")
        if getattr(event, "tag", None) is not None:
            raise _FieldError(here, f"expected no explicit YAML tags, got {event.tag} at {where}")
        self.nodes += 1
        if self.nodes > MAX_NODES:
            raise _FieldError(here, f"expected at most {MAX_NODES} YAML nodes, got more at {where}")
        self.depth += 1
        if self.depth > MAX_DEPTH + 1:  # the document's root is depth 1
            raise _FieldError(
                here, f"expected nesting at most {MAX_DEPTH} deep, got deeper at {where}"
            )
        if elem is not None:
            self.path.append(elem)
        node = super().compose_node(parent, index)
        if elem is not None:
            self.path.pop()
        self.depth -= 1
        return node


def _add_resolvers(cls: type[yaml.SafeLoader] | type[yaml.SafeDumper]) -> None:
    """The YAML 1.2 core schema (ints before floats: the first match wins)."""
    rules = [
        ("tag:yaml.org,2002:null", r"^(?:~|null|Null|NULL|)$", ["~", "n", "N", ""]),
        ("tag:yaml.org,2002:bool", r"^(?:true|True|TRUE|false|False|FALSE)$", list("tTfF")),
        ("tag:yaml.org,2002:int", r"^[-+]?(?:0|[1-9][0-9]*)$", list("-+0123456789")),
        (
            "tag:yaml.org,2002:float",
            r"^(?:[-+]?(?:[0-9]+\.[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?|[-+]?[0-9]+[eE][-+]?[0-9]+"
            r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$",
            list("-+.0123456789"),
        ),
    ]
    for tag, regexp, first in rules:
        cls.add_implicit_resolver(tag, re.compile(regexp), first)


_add_resolvers(_Loader)


class _Dumper(yaml.SafeDumper):
    """SafeDumper quoting by the same resolvers, so that every string dumps back as a string."""

    yaml_implicit_resolvers: dict[Any, Any] = {}  # noqa: RUF012


_add_resolvers(_Dumper)


def _check_keys(node: yaml.Node, path: tuple[str | int, ...]) -> None:
    """Refuse non-string and duplicate keys (depth already capped by the loader)."""
    if isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            _check_keys(item, (*path, i))
    elif isinstance(node, yaml.MappingNode):
        seen: dict[str, Any] = {}
        for key, value in node.value:
            if not isinstance(key, yaml.ScalarNode) or key.tag != "tag:yaml.org,2002:str":
                shown = repr(key.value) if isinstance(key, yaml.ScalarNode) else "a collection"
                raise _FieldError(
                    _dotted(path),
                    f"expected string keys, got key {shown} at {_where(key.start_mark)}",
                )
            if key.value in seen:
                raise _FieldError(
                    _dotted((*path, key.value)),
                    f"expected each key once, got duplicate key {key.value!r} at "
                    f"{_where(key.start_mark)} (first at {_where(seen[key.value])})",
                )
            seen[key.value] = key.start_mark
            _check_keys(value, (*path, key.value))


def _check_finite(value: object, path: tuple[str | int, ...]) -> None:
    if isinstance(value, float) and not math.isfinite(value):
        raise _FieldError(_dotted(path), f"expected a finite number, got {_show(value)}")
    if isinstance(value, dict):
        for k, v in value.items():
            _check_finite(v, (*path, str(k)))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _check_finite(v, (*path, i))


def _line_col(text: str, pos: int) -> str:
    line = text.count("\n", 0, pos) + 1
    return f"line {line}, column {pos - (text.rfind(chr(10), 0, pos) + 1) + 1}"


def _parse_yaml(text: str) -> object:
    """Parse one YAML document with the strict loader; raise _FieldError on any failure."""
    if len(text.encode("utf-8", "surrogatepass")) > MAX_FILE_BYTES:
        raise _FieldError(FILE, f"expected at most {MAX_FILE_BYTES} bytes, got more")
    loader: _Loader | None = None
    try:
        loader = _Loader(text)
        node = loader.get_single_node()
        if node is None:
            return None
        _check_keys(node, ())
        data: object = loader.construct_document(node)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        what = exc.problem or "invalid YAML"
        if exc.context and what.startswith("but "):
            what = f"{exc.context} {what}"
        elif exc.context:
            what += f" ({exc.context})"
        path = loader.path if loader is not None else []
        raise _FieldError(
            _dotted(path), f"expected valid YAML, got a syntax error at {_where(mark)}: {what}"
        ) from None
    except yaml.reader.ReaderError as exc:
        raise _FieldError(
            FILE,
            f"expected printable text, got character U+{int(exc.character):04X} at "
            f"{_line_col(text, exc.position)}",
        ) from None
    except yaml.YAMLError as exc:  # pragma: no cover - every PyYAML error is one of the above
        raise _FieldError(TOP, f"expected valid YAML, got {exc}") from None
    finally:
        if loader is not None:
            loader.dispose()
    _check_finite(data, ())
    return data


# ---------------------------------------------------------------- pydantic errors -> one line


def _show(value: object) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list | tuple):
        return "a list"
    text = repr(value)
    return text if len(text) <= _MAX_SHOWN else text[: _MAX_SHOWN - 3] + "..."


def _model_at(loc: tuple[str | int, ...]) -> type[BaseModel] | None:
    cls: type[BaseModel] = Scenario
    for part in loc:
        info = cls.model_fields.get(part) if isinstance(part, str) else None
        ann = info.annotation if info is not None else None
        if not (isinstance(ann, type) and issubclass(ann, BaseModel)):
            return None
        cls = ann
    return cls


def _field_at(loc: tuple[str | int, ...]) -> FieldInfo | None:
    parent = _model_at(loc[:-1]) if loc else None
    if parent is None or not isinstance(loc[-1], str):
        return None
    return parent.model_fields.get(loc[-1])


def _unwrap(ann: Any) -> tuple[Any, list[Any], bool]:
    """(base type, constraint metadata, nullable) of a field annotation."""
    meta: list[Any] = []
    nullable = False
    while True:
        origin = get_origin(ann)
        if origin is Annotated:
            args = get_args(ann)
            for m in args[1:]:
                meta.extend(m.metadata if isinstance(m, FieldInfo) else [m])
            ann = args[0]
        elif origin is Union or origin is UnionType:
            rest = [a for a in get_args(ann) if a is not type(None)]
            nullable = nullable or len(rest) < len(get_args(ann))
            if len(rest) != 1:
                return ann, meta, nullable
            ann = rest[0]
        else:
            return ann, meta, nullable


def _expected_value(info: FieldInfo | None) -> str:
    """'an integer >= 1 and <= 200', 'a number > 0, or null', 'one of 'a', 'b'', ..."""
    if info is None:
        return "a valid value"
    base, meta, nullable = _unwrap(info.annotation)
    meta = [*info.metadata, *meta]
    if get_origin(base) is Literal:
        text = "one of " + ", ".join(repr(a) for a in get_args(base))
    else:
        text = {int: "an integer", float: "a number", bool: "true or false", str: "a string"}.get(
            base, "a valid value"
        )
        ops = [
            (op, getattr(m, attr))
            for m in meta
            for attr, op in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<="))
            if getattr(m, attr, None) is not None
        ]
        if ops:
            text += " " + " and ".join(f"{op} {v!r}" for op, v in ops)
    return text + (", or null" if nullable else "")


def _suggest(word: object, choices: list[str]) -> str:
    if not isinstance(word, str):
        return ""
    close = difflib.get_close_matches(word, choices, n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _describe(err: ErrorDetails) -> tuple[str, str]:
    """(field path, 'expected ...') for one pydantic error."""
    loc = tuple(err["loc"])
    kind, given = err["type"], err.get("input")
    field = _dotted(loc)
    if kind == "extra_forbidden":
        parent = _model_at(loc[:-1])
        allowed = list(parent.model_fields) if parent is not None else []
        return field, (
            f"unknown key {loc[-1]!r}: expected one of {', '.join(allowed)}"
            f"{_suggest(loc[-1], allowed)}"
        )
    if kind == "missing":
        return field, f"expected {_expected_value(_field_at(loc))}, got nothing (required field)"
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        return field, f"expected a mapping of settings, got {_show(given)}"
    if kind == "value_error":
        ctx = err.get("ctx") or {}
        reason = str(ctx.get("error", err["msg"]))
        return field, f"expected consistent settings, got: {reason}"
    info = _field_at(loc)
    text = f"expected {_expected_value(info)}, got {_show(given)}"
    if kind == "literal_error" and info is not None:
        base = _unwrap(info.annotation)[0]
        text += _suggest(given, [str(a) for a in get_args(base)])
    elif info is None:
        text = f"expected {err['msg'].lower()}, got {_show(given)}"
    return field, text


def _one_line(text: str) -> str:
    return " ".join(text.splitlines())


def _raise(file: str, field: str, expected: str) -> ScenarioError:
    return ScenarioError(_one_line(file), _one_line(field), _one_line(expected))


# ---------------------------------------------------------------- overrides


def _apply_overrides(data: dict[str, object], overrides: Mapping[str, object]) -> None:
    for dotted, value in overrides.items():
        parts = dotted.split(".")
        if not all(re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", p) for p in parts):
            raise _FieldError(
                dotted or TOP,
                "expected an override path of dotted field names "
                f"(like controller.np), got {dotted!r}",
            )
        cur = data
        for i, part in enumerate(parts[:-1]):
            nxt = cur.setdefault(part, {})
            if not isinstance(nxt, dict):
                raise _FieldError(
                    ".".join(parts[: i + 1]),
                    f"expected a mapping to apply override {dotted!r} to, got {_show(nxt)}",
                )
            cur = nxt
        cur[parts[-1]] = copy.deepcopy(value)
        _check_finite(value, tuple(parts))


def parse_override(text: str) -> tuple[str, object]:
    """Parse ``path=value`` (e.g. a CLI ``--set controller.np=30``); the value is YAML.

    >>> parse_override("delay.peak_ts=2")
    ('delay.peak_ts', 2)
    """
    path, sep, raw = text.partition("=")
    path = path.strip()
    if not sep or not path:
        raise _raise("<override>", path or TOP, f"expected PATH=VALUE, got {text!r}")
    try:
        value = _parse_yaml(raw.strip())
    except _FieldError as exc:
        raise _raise("<override>", path, exc.expected) from None
    return path, value


# ---------------------------------------------------------------- public API


def _validate(data: object, overrides: Mapping[str, object] | None) -> Scenario:
    if data is None:
        raise _FieldError(TOP, "expected a mapping of scenario fields, got an empty document")
    if not isinstance(data, dict):
        raise _FieldError(TOP, f"expected a mapping of scenario fields, got {_show(data)}")
    if overrides:
        _apply_overrides(data, overrides)
    try:
        return Scenario.model_validate(data, strict=True)
    except ValidationError as exc:
        found = []
        for err in exc.errors(include_url=False):
            field, expected = _describe(err)
            if overrides and any(field == k or field.startswith(k + ".") for k in overrides):
                expected += " (value set by override)"
            found.append((field, expected))
        raise _FieldError(*found[0], more=tuple(found[1:])) from None


def scenario_from_text(
    text: str, *, source: str, overrides: Mapping[str, object] | None = None
) -> Scenario:
    """Validate a scenario given as YAML text; ``source`` names it in error messages.

    Trace files are not checked here (there is no directory to resolve them against); use
    :func:`load_scenario` or :func:`resolve_trace_file` for that.
    """
    try:
        return _validate(_parse_yaml(text), overrides)
    except _FieldError as exc:
        more = tuple((_one_line(f), _one_line(e)) for f, e in exc.more)
        raise ScenarioError(
            _one_line(source), _one_line(exc.field), _one_line(exc.expected), more
        ) from None


def _read_text(path: Path) -> str:
    name = str(path)
    try:
        st = os.stat(path)
        if stat.S_ISDIR(st.st_mode):
            raise _raise(name, FILE, "expected a scenario file, got a directory")
        if not stat.S_ISREG(st.st_mode):
            raise _raise(name, FILE, "expected a regular file, got a device, pipe or socket")
        if st.st_size > MAX_FILE_BYTES:
            raise _raise(name, FILE, f"expected at most {MAX_FILE_BYTES} bytes, got {st.st_size}")
        with path.open("rb") as fh:
            raw = fh.read(MAX_FILE_BYTES + 1)
    except FileNotFoundError:
        raise _raise(name, FILE, "expected an existing scenario file, got no such file") from None
    except PermissionError:
        raise _raise(name, FILE, "expected a readable file, got permission denied") from None
    except OSError as exc:
        raise _raise(name, FILE, f"expected a readable file, got {exc.strerror}") from None
    if len(raw) > MAX_FILE_BYTES:
        raise _raise(name, FILE, f"expected at most {MAX_FILE_BYTES} bytes, got more")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        raise _raise(
            name,
            FILE,
            f"expected UTF-8 text, got byte 0x{raw[exc.start]:02x} at "
            f"offset {exc.start} (line {line})",
        ) from None


def load_scenario(
    path: Path,
    *,
    overrides: Mapping[str, object] | None = None,
    files_dir: Path | None = None,
) -> Scenario:
    """Read, parse and validate a scenario file; ``overrides`` maps dotted paths to values.

    Overrides (``{"seed": 3, "delay.peak_ts": 2}``) are applied to the parsed YAML before
    validation, so they are checked like the file's own values.  A ``delay.trace_file`` is
    checked with :func:`resolve_trace_file`, a ``plant.fmu_file`` with :func:`resolve_fmu_file`
    (the FMU's contents are checked when the plant is built, before a run starts); relative
    ones start from the scenario's directory, or from ``files_dir`` when given.  A
    ``track.waypoints_file`` is resolved the same way, read and checked, and its points
    carried inline in ``track.waypoints`` (so the resolved scenario, and every node reading
    it, needs no file).  A horizon previewing less than the stated minimum emits one
    :class:`~hilbench.scenario.preview.HorizonWarning` line (not an error).
    """
    path = Path(path)
    scenario = scenario_from_text(_read_text(path), source=str(path), overrides=overrides)
    # the files' directory: the scenario's own, or (a node process reading the run
    # directory's copy) the original scenario's, ``files_dir``
    anchor = path if files_dir is None else Path(files_dir) / path.name
    if scenario.delay.trace_file is not None:
        resolve_trace_file(scenario, anchor)
    if scenario.plant.fmu_file is not None:
        resolve_fmu_file(scenario, anchor)
    track = scenario.track
    if track.kind == "waypoints" and track.waypoints is None:
        from hilbench.track.waypoints import read_waypoints  # the track layer imports us

        points = read_waypoints(resolve_waypoints_file(scenario, anchor))
        scenario = scenario.model_copy(
            update={"track": track.model_copy(update={"waypoints": points})}
        )
    warn_preview(scenario, str(path))
    return scenario


def _roots(scenario_path: Path) -> Iterator[Path]:
    yield scenario_path.resolve().parent
    yield SCENARIOS_DIR.resolve()


def resolve_trace_file(scenario: Scenario, scenario_path: Path) -> Path:
    """The absolute path of ``delay.trace_file`` (see :func:`resolve_scenario_file`)."""
    return resolve_scenario_file(scenario.delay.trace_file, "delay.trace_file", scenario_path)


def resolve_fmu_file(scenario: Scenario, scenario_path: Path) -> Path:
    """The absolute path of ``plant.fmu_file`` (see :func:`resolve_scenario_file`)."""
    return resolve_scenario_file(scenario.plant.fmu_file, "plant.fmu_file", scenario_path)


def resolve_waypoints_file(scenario: Scenario, scenario_path: Path) -> Path:
    """The absolute path of ``track.waypoints_file`` (see :func:`resolve_scenario_file`)."""
    return resolve_scenario_file(
        scenario.track.waypoints_file, "track.waypoints_file", scenario_path
    )


def resolve_scenario_file(raw: str | None, field: str, scenario_path: Path) -> Path:
    """The absolute path of a file a scenario names (``field``), inside an allowed root.

    The allowed roots are the scenario file's directory tree and the repository's
    ``scenarios/`` directory.  A relative path is tried against the scenario's directory,
    then against ``scenarios/``; symlinks are followed before the check, so neither ``..``
    nor a link can escape.  Absolute paths are accepted only inside a root.
    """
    file = str(scenario_path)
    if not raw:
        raise _raise(file, field, "expected a file path, got null")
    roots = list(_roots(scenario_path))

    def inside(p: Path) -> bool:
        return any(p.is_relative_to(r) for r in roots)

    primary = (roots[0] / raw).resolve()
    if not inside(primary):
        raise _raise(
            file,
            field,
            f"expected a path inside {roots[0]} or {roots[1]} (no absolute path elsewhere, "
            f"no '..' escape, no symlink out), got {raw!r}",
        )
    if primary.is_file():
        return primary
    if not Path(raw).is_absolute():
        fallback = (roots[1] / raw).resolve()
        if inside(fallback) and fallback.is_file():
            return fallback
    raise _raise(file, field, f"expected an existing file, got {raw!r} (not found at {primary})")


def dump_scenario(scenario: Scenario, *, overrides: Mapping[str, object] | None = None) -> str:
    """The resolved scenario as YAML: every field, in model order; loads back equal.

    ``overrides`` (the command line's ``--set``) are echoed as ``# --set PATH=VALUE`` comment
    lines under the header (:func:`set_lines` reads them back); their values are in the body.
    """
    body = yaml.dump(
        scenario.model_dump(mode="python"),
        Dumper=_Dumper,
        sort_keys=False,
        default_flow_style=False,
        allow_unicode=True,
        width=100,
    )
    sets = "".join(f"# --set {format_override(k, v)}\n" for k, v in (overrides or {}).items())
    return "# hilbench resolved scenario: every field, defaults filled in\n" + sets + body


def format_override(path: str, value: object) -> str:
    """``path=value`` with the value as one line of YAML (what ``parse_override`` reads)."""
    text = yaml.safe_dump(value, default_flow_style=True, width=10**6).strip()
    return f"{path}={text.removesuffix('...').strip()}"


def set_lines(text: str) -> list[str]:
    """The ``PATH=VALUE`` overrides a resolved scenario file records (``# --set`` lines)."""
    out = []
    for line in text.splitlines():
        if not line.startswith("#"):
            break
        if line.startswith("# --set "):
            out.append(line.removeprefix("# --set "))
    return out
