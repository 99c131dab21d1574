"""The strict YAML reader of scenario files (a :class:`yaml.SafeLoader` that refuses more).

The YAML reader is a :class:`yaml.SafeLoader` subclass that is stricter still:

* size cap :data:`MAX_FILE_BYTES` (1 MiB) and nesting cap :data:`MAX_DEPTH`;
* no anchors, aliases or explicit tags (aliases are the "billion laughs" vector, and a
  scenario has no use for any of them);
* duplicate keys and non-string keys are errors;
* scalars resolve by the YAML 1.2 core schema: ``1e-6`` is a number, ``no``/``on`` are
  strings, ``010`` is a string (no octal), no dates, no sexagesimal, no ``<<`` merge keys;
* ``.inf`` / ``.nan`` are refused everywhere.
"""

from __future__ import annotations

import math
import re
from typing import Any

import yaml

__all__ = [
    "FILE",
    "MAX_DEPTH",
    "MAX_FILE_BYTES",
    "MAX_NODES",
    "TOP",
    "Dumper",
    "FieldError",
    "add_resolvers",
    "check_finite",
    "dotted",
    "parse_yaml",
    "show",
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

# ---------------------------------------------------------------- YAML: strict safe loader

_MAX_SHOWN = 60


class FieldError(Exception):
    """Internal: a problem at a field path; turned into ScenarioError with the file name."""

    def __init__(self, field: str, expected: str, more: tuple[tuple[str, str], ...] = ()) -> None:
        super().__init__(expected)
        self.field = field
        self.expected = expected
        self.more = more


def _where(mark: Any) -> str:
    return f"line {mark.line + 1}, column {mark.column + 1}" if mark is not None else "?"


def dotted(parts: tuple[str | int, ...] | list[str | int]) -> str:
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
        here = dotted(self.path if elem is None else [*self.path, elem])
        event: Any = self.peek_event()  # type: ignore[no-untyped-call]
        where = _where(event.start_mark)
        if isinstance(event, yaml.AliasEvent):
            raise FieldError(
                here,
                "expected no YAML aliases (billion-laughs guard), got alias "
                f"*{event.anchor} at {where}",
            )
        if getattr(event, "anchor", None) is not None:
            raise FieldError(here, f"expected no YAML anchors, got &{event.anchor} at {where}")
        if getattr(event, "tag", None) is not None:
            raise FieldError(here, f"expected no explicit YAML tags, got {event.tag} at {where}")
        self.nodes += 1
        if self.nodes > MAX_NODES:
            raise FieldError(here, f"expected at most {MAX_NODES} YAML nodes, got more at {where}")
        self.depth += 1
        if self.depth > MAX_DEPTH + 1:  # the document's root is depth 1
            raise FieldError(
                here, f"expected nesting at most {MAX_DEPTH} deep, got deeper at {where}"
            )
        if elem is not None:
            self.path.append(elem)
        node = super().compose_node(parent, index)
        if elem is not None:
            self.path.pop()
        self.depth -= 1
        return node


def add_resolvers(cls: type[yaml.SafeLoader] | type[yaml.SafeDumper]) -> None:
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


add_resolvers(_Loader)


class Dumper(yaml.SafeDumper):
    """SafeDumper quoting by the same resolvers, so that every string dumps back as a string."""

    yaml_implicit_resolvers: dict[Any, Any] = {}  # noqa: RUF012


add_resolvers(Dumper)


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
                raise FieldError(
                    dotted(path),
                    f"expected string keys, got key {shown} at {_where(key.start_mark)}",
                )
            if key.value in seen:
                raise FieldError(
                    dotted((*path, key.value)),
                    f"expected each key once, got duplicate key {key.value!r} at "
                    f"{_where(key.start_mark)} (first at {_where(seen[key.value])})",
                )
            seen[key.value] = key.start_mark
            _check_keys(value, (*path, key.value))


def check_finite(value: object, path: tuple[str | int, ...]) -> None:
    if isinstance(value, float) and not math.isfinite(value):
        raise FieldError(dotted(path), f"expected a finite number, got {show(value)}")
    if isinstance(value, dict):
        for k, v in value.items():
            check_finite(v, (*path, str(k)))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            check_finite(v, (*path, i))


def _line_col(text: str, pos: int) -> str:
    line = text.count("\n", 0, pos) + 1
    return f"line {line}, column {pos - (text.rfind(chr(10), 0, pos) + 1) + 1}"


def parse_yaml(text: str) -> object:
    """Parse one YAML document with the strict loader; raise FieldError on any failure."""
    if len(text.encode("utf-8", "surrogatepass")) > MAX_FILE_BYTES:
        raise FieldError(FILE, f"expected at most {MAX_FILE_BYTES} bytes, got more")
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
        raise FieldError(
            dotted(path), f"expected valid YAML, got a syntax error at {_where(mark)}: {what}"
        ) from None
    except yaml.reader.ReaderError as exc:
        raise FieldError(
            FILE,
            f"expected printable text, got character U+{int(exc.character):04X} at "
            f"{_line_col(text, exc.position)}",
        ) from None
    except yaml.YAMLError as exc:  # pragma: no cover - every PyYAML error is one of the above
        raise FieldError(TOP, f"expected valid YAML, got {exc}") from None
    finally:
        if loader is not None:
            loader.dispose()
    check_finite(data, ())
    return data


def show(value: object) -> str:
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
