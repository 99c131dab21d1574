"""Every bad scenario gives exactly one ScenarioError: one line, file, field path, 'expected'."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from typer.testing import CliRunner

from hilbench.cli.app import app
from hilbench.errors import ScenarioError
from hilbench.scenario import MAX_FILE_BYTES, load_scenario, parse_override, scenario_from_text
from hilbench.scenario.explain import describe

BOMB = (
    "\n".join(
        ['a: &a ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
        + [
            f"{c}: &{c} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]"
            for p, c in zip("abcdefgh", "bcdefghi", strict=True)
        ]
    )
    + "\n"
)

# (id, file content, expected field path, phrase the message must contain)
BAD: list[tuple[str, str | bytes, str, str]] = [
    # --- the file and the document as a whole
    ("empty-file", "", "<top-level>", "got an empty document"),
    ("only-comment", "# nothing here\n", "<top-level>", "got an empty document"),
    ("top-list", "- seed: 1\n", "<top-level>", "expected a mapping of scenario fields, got a list"),
    ("top-scalar", "hello\n", "<top-level>", "got 'hello'"),
    ("not-utf8", b"name: caf\xe9\n", "<file>", "expected UTF-8 text, got byte 0xe9"),
    ("non-printable", "name: a\x07b\n", "<file>", "expected printable text, got character U+0007"),
    (
        "huge-file",
        "name: " + "x" * (MAX_FILE_BYTES + 10) + "\n",
        "<file>",
        f"expected at most {MAX_FILE_BYTES} bytes",
    ),
    (
        "two-documents",
        "seed: 1\n---\nseed: 2\n",
        "<top-level>",
        "expected a single document in the stream but found another document",
    ),
    # --- broken YAML (line:column)
    ("unclosed-flow", "seed: [1\n", "seed", "syntax error at line 2, column 1"),
    (
        "bad-indent",
        "track:\n    kind: tanh\n  lead_in_m: 150\n",
        "<top-level>",
        "syntax error at line 3, column 3",
    ),
    ("tab-indent", "\tseed: 1\n", "<top-level>", "syntax error at line 1, column 1"),
    ("unclosed-quote", "seed: 1\nname: 'abc\n", "<top-level>", "while scanning a quoted scalar"),
    ("mapping-in-scalar", "seed: 1: 2\n", "<top-level>", "mapping values are not allowed"),
    # --- YAML features refused
    ("billion-laughs", BOMB, "a", "expected no YAML anchors"),
    ("alias", "seed: *x\n", "seed", "expected no YAML aliases"),
    ("merge-key", "base: &b {np: 3}\ncontroller:\n  <<: *b\n", "base", "no YAML anchors"),
    ("explicit-tag", "seed: !!int 3\n", "seed", "expected no explicit YAML tags"),
    (
        "python-tag",
        "name: !!python/object/apply:os.system ['true']\n",
        "name",
        "no explicit YAML tags",
    ),
    (
        "too-deep",
        "name: " + "[" * 40 + "]" * 40 + "\n",
        "name" + "[0]" * 16,
        "expected nesting at most",
    ),
    (
        "too-many-nodes",
        "description: [" + "1, " * 20000 + "]\n",
        "description[9997]",
        "expected at most 10000 YAML nodes",
    ),
    ("duplicate-key", "seed: 1\nseed: 2\n", "seed", "got duplicate key 'seed' at line 2"),
    ("duplicate-nested", "controller:\n  np: 20\n  np: 30\n", "controller.np", "duplicate key"),
    ("int-key", "1: x\n", "<top-level>", "expected string keys, got key '1'"),
    ("collection-key", "? [a]\n: 1\n", "<top-level>", "expected string keys"),
    # --- wrong types
    ("float-for-int", "seed: 1.5\n", "seed", "expected an integer >= 0"),
    ("float-for-int-deep", "controller:\n  np: 20.0\n", "controller.np", "got 20.0"),
    ("word-for-number", "speed_kmh: fast\n", "speed_kmh", "expected a number > 0 and <= 300"),
    ("quoted-number", "speed_kmh: '120'\n", "speed_kmh", "got '120'"),
    ("leading-zero", "seed: 010\n", "seed", "got '010'"),
    (
        "int-for-bool",
        "controller:\n  osqp:\n    polish: 1\n",
        "controller.osqp.polish",
        "expected true or false, got 1",
    ),
    (
        "yaml11-no",
        "controller:\n  osqp:\n    polish: no\n",
        "controller.osqp.polish",
        "expected true or false, got 'no'",
    ),
    ("scalar-for-block", "track: 5\n", "track", "expected a mapping of settings, got 5"),
    ("list-for-block", "controller: [1, 2]\n", "controller", "got a list"),
    ("null-not-allowed", "ts_s: null\n", "ts_s", "got null"),
    ("number-for-string", "name: 5\n", "name", "expected a string, got 5"),
    ("bad-literal", "delay:\n  kind: gausian\n", "delay.kind", "(did you mean 'gaussian'?)"),
    ("bad-literal-deep", "bus:\n  interface: can0\n", "bus.interface", "expected one of 'auto'"),
    # --- unknown keys at several depths
    ("unknown-top", "sped_kmh: 100\n", "sped_kmh", "(did you mean 'speed_kmh'?)"),
    (
        "unknown-depth2",
        "controller:\n  npp: 3\n",
        "controller.npp",
        "unknown key 'npp': expected one of kind, solver, np, nc",
    ),
    (
        "unknown-depth3",
        "controller:\n  horizon:\n    np_mn: 3\n",
        "controller.horizon.np_mn",
        "did you mean 'np_min'?",
    ),
    ("unknown-no-match", "zzzz: 1\n", "zzzz", "expected one of name, description, seed"),
    # --- out of range
    ("too-fast", "speed_kmh: 400\n", "speed_kmh", "expected a number > 0 and <= 300, got 400"),
    ("ts-too-small", "ts_s: 0.0001\n", "ts_s", ">= 0.005"),
    ("negative-seed", "seed: -1\n", "seed", "expected an integer >= 0"),
    (
        "np-min-low",
        "controller:\n  horizon:\n    np_min: 1\n",
        "controller.horizon.np_min",
        "expected an integer >= 2 and <= 200, got 1",
    ),
    ("nullable-range", "duration_s: -1\n", "duration_s", "<= 3600, or null, got -1"),
    ("infinite", "controller:\n  q_yaw: .inf\n", "controller.q_yaw", "expected a finite number"),
    ("nan", "delay:\n  mean_s: .nan\n", "delay.mean_s", "expected a finite number"),
    # --- cross-field validators (the field path of the model that raised)
    (
        "np-min-gt-max",
        "controller:\n  horizon:\n    np_min: 50\n    np_max: 10\n",
        "controller.horizon",
        "np_min must not exceed np_max",
    ),
    ("nc-gt-np", "controller:\n  np: 10\n  nc: 12\n", "controller", "nc must not exceed np"),
    (
        "peak-twice",
        "delay:\n  kind: gaussian\n  peak_s: 0.04\n  peak_ts: 2\n",
        "delay",
        "give peak_s or peak_ts, not both",
    ),
    ("constant-no-value", "delay:\n  kind: constant\n", "delay", "needs value_s"),
    ("trace-no-file", "delay:\n  kind: trace\n", "delay", "needs trace_file"),
    ("gaussian-no-peak", "delay:\n  kind: gaussian\n", "delay", "needs peak_s or peak_ts"),
    (
        "dt-gt-ts",
        "ts_s: 0.005\nplant:\n  dt_s: 0.01\n",
        "<top-level>",
        "plant.dt_s must not exceed ts_s",
    ),
    # --- trace files must stay inside the scenario's tree or scenarios/
    (
        "trace-dotdot",
        "delay:\n  kind: trace\n  trace_file: ../outside.txt\n",
        "delay.trace_file",
        "no '..' escape",
    ),
    (
        "trace-absolute",
        "delay:\n  kind: trace\n  trace_file: /etc/hostname\n",
        "delay.trace_file",
        "no absolute path elsewhere",
    ),
    (
        "trace-missing",
        "delay:\n  kind: trace\n  trace_file: traces/none.txt\n",
        "delay.trace_file",
        "expected an existing file, got 'traces/none.txt'",
    ),
    (
        "trace-symlink-out",
        "delay:\n  kind: trace\n  trace_file: link.txt\n",
        "delay.trace_file",
        "no '..' escape",
    ),
]


@pytest.fixture
def scen_dir(tmp_path: Path) -> Path:
    """tmp/outside.txt exists (outside), tmp/scen/ holds the scenario and a symlink out."""
    (tmp_path / "outside.txt").write_text("0.01\n")
    d = tmp_path / "scen"
    d.mkdir()
    (d / "link.txt").symlink_to(tmp_path / "outside.txt")
    return d


def _check(err: ScenarioError, file: str, field: str, phrase: str) -> None:
    msg = str(err)
    assert "\n" not in msg and "\r" not in msg
    assert msg.startswith(f"{file}: {field}: "), msg
    assert err.file == file and err.field == field
    assert "expected" in msg
    assert phrase in msg, msg
    assert err.__cause__ is None
    assert err.__context__ is None or err.__suppress_context__


def test_table_is_large_and_distinct() -> None:
    assert len(BAD) >= 30
    assert len({case[0] for case in BAD}) == len(BAD)
    assert len({case[1] for case in BAD}) == len(BAD)


@pytest.mark.parametrize(("text", "field", "phrase"), [c[1:] for c in BAD], ids=[c[0] for c in BAD])
def test_bad_scenario(scen_dir: Path, text: str | bytes, field: str, phrase: str) -> None:
    path = scen_dir / "case.yaml"
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    _check(info.value, str(path), field, phrase)


def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "nope.yaml"
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    _check(info.value, str(path), "<file>", "expected an existing scenario file")


def test_directory(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError) as info:
        load_scenario(tmp_path)
    _check(info.value, str(tmp_path), "<file>", "got a directory")


def test_fifo_is_not_read(tmp_path: Path) -> None:
    fifo = tmp_path / "pipe.yaml"
    os.mkfifo(fifo)
    with pytest.raises(ScenarioError) as info:
        load_scenario(fifo)  # would block forever if opened
    _check(info.value, str(fifo), "<file>", "expected a regular file")


def test_unreadable(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "secret.yaml"
    path.write_text("seed: 1\n")

    def refuse(self: Path, *args: object, **kwargs: object) -> None:
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(Path, "open", refuse)  # works as root, unlike chmod 0
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    _check(info.value, str(path), "<file>", "permission denied")


def test_source_name_from_text() -> None:
    with pytest.raises(ScenarioError) as info:
        scenario_from_text("seed: x\n", source="<stdin>")
    _check(info.value, "<stdin>", "seed", "expected an integer")


def test_override_errors(scen_dir: Path) -> None:
    path = scen_dir / "ok.yaml"
    path.write_text("seed: 1\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path, overrides={"controller.npp": 5})
    _check(info.value, str(path), "controller.npp", "(value set by override)")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path, overrides={"seed.x": 5})
    _check(info.value, str(path), "seed", "expected a mapping to apply override 'seed.x'")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path, overrides={"delay..kind": "none"})
    _check(info.value, str(path), "delay..kind", "expected an override path")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path, overrides={"delay.peak_ts": -2})
    _check(info.value, str(path), "delay.peak_ts", "expected a number > 0")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path, overrides={"speed_kmh": float("nan")})
    _check(info.value, str(path), "speed_kmh", "expected a finite number")


def test_parse_override_errors() -> None:
    with pytest.raises(ScenarioError) as info:
        parse_override("seed")
    _check(info.value, "<override>", "seed", "expected PATH=VALUE")
    with pytest.raises(ScenarioError) as info:
        parse_override("seed=*x")
    _check(info.value, "<override>", "seed", "no YAML aliases")


def test_missing_required_field_message() -> None:
    # The model has no required field today; the formatter still handles pydantic's 'missing'.
    field, expected = describe(
        {"type": "missing", "loc": ("delay", "kind"), "msg": "Field required", "input": {}}
    )
    assert field == "delay.kind"
    assert expected.startswith("expected one of 'none'") and "required field" in expected


def test_text_size_cap() -> None:
    with pytest.raises(ScenarioError) as info:
        scenario_from_text("name: " + "é" * MAX_FILE_BYTES, source="<stdin>")  # 2 bytes each
    _check(info.value, "<stdin>", "<file>", f"expected at most {MAX_FILE_BYTES} bytes")


def test_every_error_of_a_scenario_is_shown_one_per_line(scen_dir: Path) -> None:
    path = scen_dir / "several.yaml"
    path.write_text("seed: -1\nspeed_kmh: 0\nts_s: 5\n", encoding="utf-8")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    lines = str(info.value).splitlines()
    assert [ln.split(": ")[1] for ln in lines] == ["seed", "speed_kmh", "ts_s"]
    assert all(ln.startswith(f"{path}: ") and "expected" in ln for ln in lines)
    assert info.value.field == "seed" and len(info.value.more) == 2
    res = CliRunner().invoke(app, ["sim", str(path)])
    assert res.exit_code == 2
    shown = res.output.strip().splitlines()
    assert [ln.split(": ")[2] for ln in shown] == ["seed", "speed_kmh", "ts_s"]
    assert all(ln.startswith("error: ") for ln in shown)
