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
from tests.scenario.bad_cases import BAD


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
