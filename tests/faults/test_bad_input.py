"""Bad input at the CLI edge: one clear line on stderr, exit 2, no traceback, no run dir.

Every bad scenario of tests/scenario (and the fault and safety blocks added here) through
``hilbench sim`` and ``hilbench run``; an unreadable or inconsistent DBC named by
``bus.dbc_file``; bad CLI arguments.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from typer.testing import CliRunner

from hilbench.bus.codec import DEFAULT_DBC
from hilbench.cli.app import app
from tests.helpers import scenario_file
from tests.scenario.bad_cases import BAD

from .conftest import FaultTable

BAD_FAULTS: list[tuple[str, str, str]] = [
    # (id, YAML added to a good scenario, phrase the message must contain)
    ("loss-p-above-1", "faults:\n  loss: {p: 1.5}\n", "faults.loss.p"),
    ("loss-p-negative", "faults:\n  loss: {p: -0.1}\n", "faults.loss.p"),
    ("loss-p-string", "faults:\n  loss: {p: '0.1'}\n", "faults.loss.p"),
    ("ge-unknown-key", "faults:\n  gilbert_elliott: {p: 0.1}\n", "faults.gilbert_elliott.p"),
    ("ge-nan", "faults:\n  gilbert_elliott: {p_good_to_bad: .nan}\n", "p_good_to_bad"),
    ("dup-list", "faults:\n  duplicate: [0.1]\n", "faults.duplicate"),
    ("reorder-negative", "faults:\n  reorder: {p: 0.1, extra_delay_s: -1}\n", "extra_delay_s"),
    ("reorder-huge", "faults:\n  reorder: {p: 0.1, extra_delay_s: 60}\n", "extra_delay_s"),
    ("corrupt-zero-bits", "faults:\n  corrupt: {p: 0.1, bits: 0}\n", "faults.corrupt.bits"),
    ("corrupt-float-bits", "faults:\n  corrupt: {p: 0.1, bits: 2.5}\n", "faults.corrupt.bits"),
    ("outage-negative", "faults:\n  outages:\n    - {start_s: -1}\n", "faults.outages[0].start_s"),
    ("outages-scalar", "faults:\n  outages: 5\n", "faults.outages"),
    ("outage-typo", "faults:\n  outages:\n    - {start: 1}\n", "faults.outages[0].start"),
    ("unknown-fault", "faults:\n  jitter: {p: 0.1}\n", "faults.jitter"),
    ("timeout-zero", "sbw:\n  timeout_cycles: 0\n", "sbw.timeout_cycles"),
    ("reaction-unknown", "sbw:\n  safe_reaction: brake\n", "sbw.safe_reaction"),
    ("window-too-big", "sbw:\n  counter_window: 9\n", "sbw.counter_window"),
    ("dbc-missing", "bus:\n  dbc_file: none.dbc\n", "bus.dbc_file: expected an existing file"),
    ("dbc-outside", "bus:\n  dbc_file: ../../x.dbc\n", "bus.dbc_file: expected a path inside"),
]

runner = CliRunner()


def _check(args: list[str], out: Path, phrase: str) -> str:
    res = runner.invoke(app, args)
    assert res.exit_code == 2, (res.exit_code, res.stderr, res.stdout)
    err = res.stderr
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err + res.stdout
    assert phrase in err, (phrase, err)
    assert not out.exists()  # no partial run directory
    return err


def _both(path: Path, tmp: Path, phrase: str) -> None:
    _check(["sim", str(path), "-o", str(tmp / "sim-out"), "-q"], tmp / "sim-out", phrase)
    run = ["run", str(path), "-o", str(tmp / "run-out"), "-q", "-i", "virtual"]
    _check(run, tmp / "run-out", phrase)


@pytest.mark.parametrize(
    ("case", "content", "field"), [pytest.param(i, c, f, id=i) for i, c, f, _p in BAD]
)
def test_bad_scenario_gives_one_line_and_exit_2(
    tmp_path: Path, case: str, content: str | bytes, field: str, fault_table: FaultTable
) -> None:
    """The message names the file and the field path (its wording: tests/scenario)."""
    (tmp_path / "outside.txt").write_text("0.01\n")
    d = tmp_path / "scen"
    d.mkdir()
    (d / "link.txt").symlink_to(tmp_path / "outside.txt")
    path = d / "bad.yaml"
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8")
    _both(path, tmp_path, f"{path}: {field}: ")
    fault_table.record("bad scenario", case, "exit 2, one line, no run dir (sim and run)")


@pytest.mark.parametrize(
    ("case", "extra", "phrase"), [pytest.param(i, e, p, id=i) for i, e, p in BAD_FAULTS]
)
def test_bad_fault_and_safety_blocks(
    tmp_path: Path, case: str, extra: str, phrase: str, fault_table: FaultTable
) -> None:
    path = scenario_file(tmp_path / "a" / "b", extra)
    _both(path, tmp_path, phrase)
    fault_table.record("bad scenario", case, "exit 2, one line, no run dir (sim and run)")


def _dbc_variants() -> dict[str, str]:
    text = DEFAULT_DBC.read_text(encoding="utf-8")
    lines = text.splitlines(keepends=True)
    # VEH_Stamp (ID 288) removed with every line that refers to it
    start = text.index("BO_ 288 VEH_Stamp")
    end = text.index("\n\n", start) + 2
    without = text[:start] + text[end:]
    without = "".join(ln for ln in without.splitlines(keepends=True) if " 288 " not in ln)
    bad_counter = text.replace(
        ' SG_ AliveCounter : 52|4@1+ (1,0) [0|15] "" VCU\n SG_ CRC : 56|8@1+ (1,0) [0|255] '
        '"" VCU\n\nBO_ 292',
        ' SG_ AliveCounter : 52|3@1+ (1,0) [0|7] "" VCU\n SG_ CRC : 56|8@1+ (1,0) [0|255] '
        '"" VCU\n\nBO_ 292',
        1,
    )
    assert bad_counter != text
    return {
        "truncated-lines": "".join(lines[: len(lines) * 2 // 5]),
        "truncated-mid-line": text[: len(text) // 3 + 7],
        "missing-message": without,
        "bad-counter-width": bad_counter,
        "binary": "\x00\x01garbage\x7f" * 50,
        "empty": "",
    }


DBC_PHRASES = {
    "truncated-lines": "",  # loads: refused for what the bench misses in it
    "truncated-mid-line": "cannot load the DBC",
    "missing-message": "lacks message(s) the bench needs: VEH_Stamp",
    "bad-counter-width": "VEH_Velocity.AliveCounter must be 4 bits",
    "binary": "cannot load the DBC",
    "empty": "",
}


@pytest.mark.parametrize("variant", sorted(DBC_PHRASES))
def test_unreadable_or_inconsistent_dbc(
    tmp_path: Path, variant: str, fault_table: FaultTable
) -> None:
    d = tmp_path / "scen"
    d.mkdir()
    (d / "bad.dbc").write_text(_dbc_variants()[variant], encoding="utf-8")
    path = scenario_file(d, "bus:\n  dbc_file: bad.dbc\n")
    _both(path, tmp_path, "bus.dbc_file: " + str(d / "bad.dbc"))
    err = _check(["sim", str(path), "-o", str(tmp_path / "o"), "-q"], tmp_path / "o", "")
    assert DBC_PHRASES[variant] in err
    fault_table.record("bad DBC", variant, "exit 2, one line, no run dir (sim and run)")


def test_a_good_copy_of_the_dbc_works(tmp_path: Path) -> None:
    d = tmp_path / "scen"
    d.mkdir()
    (d / "copy.dbc").write_text(DEFAULT_DBC.read_text(encoding="utf-8"), encoding="utf-8")
    path = scenario_file(d, "bus:\n  dbc_file: copy.dbc\n", duration=0.2)
    res = runner.invoke(app, ["run", str(path), "-o", str(tmp_path / "run"), "-q", "-i", "virtual"])
    assert res.exit_code == 0, res.stderr
    assert (tmp_path / "run" / "metrics.json").exists()


@pytest.mark.parametrize(
    ("case", "args", "phrase"),
    [
        ("run -i can0", ["run", "{scn}", "-i", "can0"], "interface 'can0': expected auto, virtual"),
        ("run --seed -5", ["run", "{scn}", "--seed", "-5"], "seed: expected an integer >= 0"),
        ("sim --seed -5", ["sim", "{scn}", "--seed", "-5"], "seed: expected an integer >= 0"),
        ("run missing.yaml", ["run", "{dir}/missing.yaml"], "expected an existing scenario"),
    ],
)
def test_bad_cli_arguments(
    tmp_path: Path, case: str, args: list[str], phrase: str, fault_table: FaultTable
) -> None:
    path = scenario_file(tmp_path)
    argv = [a.format(scn=path, dir=tmp_path) for a in args] + ["-o", str(tmp_path / "out")]
    _check(argv, tmp_path / "out", phrase)
    fault_table.record("bad CLI argument", case, "exit 2, one line, no run dir")


def test_bad_role_is_refused(tmp_path: Path, fault_table: FaultTable) -> None:
    path = scenario_file(tmp_path)
    res = runner.invoke(app, ["node", "brake", str(path)])
    assert res.exit_code == 2
    assert re.search(r"expected one of recorder, vcu, gateway, plant, got 'brake'", res.stderr)
    assert "Traceback" not in res.stderr + res.stdout
    fault_table.record("bad CLI argument", "node brake (unknown role)", "exit 2, names the roles")
