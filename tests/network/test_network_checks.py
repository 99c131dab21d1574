"""Bad network sections: one line naming the file, the field and what was expected; exit 2 at
the command line and nothing written (docs/network.md, "Checks")."""

from __future__ import annotations

import json
import re
import struct
import zlib
from pathlib import Path

import pytest
from typer.testing import CliRunner

from hilbench.cli.app import app
from hilbench.errors import ScenarioError
from hilbench.network import restbus_log
from hilbench.network.plan import check_network, network_plan
from hilbench.scenario import load_scenario
from tests.helpers import DBC

DATA = Path(__file__).parent / "data"

SCENARIO = """\
name: net
seed: 2
speed_kmh: 120.0
ts_s: 0.04
duration_s: 0.4
controller: {{kind: mpc}}
delay: {{kind: none}}
bus:
{bus}
"""

GOOD_LOG = "(1.000000) vcan0 321#00\n(1.010000) vcan0 322#0011\n(1.030000) vcan0 323#R\n"


def write(tmp: Path, bus: str, **files: str | bytes) -> Path:
    for key, body in files.items():
        p = tmp / key.replace("_", ".")
        p.write_bytes(body) if isinstance(body, bytes) else p.write_text(body, encoding="utf-8")
    path = tmp / "net.yaml"
    path.write_text(SCENARIO.format(bus=bus), encoding="utf-8")
    return path


def restbus_dbc(extra_msgs: str = "", cycles: bool = True) -> str:
    text = (DATA / "restbus.dbc").read_text(encoding="utf-8")
    if extra_msgs:
        text = text.replace("BA_DEF_ BO_", extra_msgs + "\nBA_DEF_ BO_", 1)
    if not cycles:
        text = "\n".join(ln for ln in text.splitlines() if '"GenMsgCycleTime" BO_' not in ln)
    return text


def bench_dbc(baudrate: int | None, fd: int | None) -> str:
    lines = DBC.read_text(encoding="utf-8").splitlines()
    out = []
    for ln in lines:
        if ln.startswith("BA_DEF_DEF_ ") and ("Baudrate" in ln):
            continue
        if ln.startswith('BA_ "Baudrate" '):
            if baudrate is not None:
                out.append(f'BA_ "Baudrate" {baudrate};')
        elif ln.startswith('BA_ "BaudrateCANFD" '):
            if fd is not None:
                out.append(f'BA_ "BaudrateCANFD" {fd};')
        else:
            out.append(ln)
    return "\n".join(out) + "\n"


def problem(path: Path) -> str:
    scn = load_scenario(path)
    with pytest.raises(ScenarioError) as exc:
        check_network(scn, path.parent, scenario_file=str(path))
    text = str(exc.value)
    assert "\n" not in text
    return text


TIMED = "  timing: {bitrate: 500000}\n"


def test_a_good_section_passes_and_resolves_the_dbc_rates(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        "  timing: {}\n  restbus:\n    - {kind: dbc, dbc_file: rb.dbc}\n"
        "    - {kind: log, log_file: rb.log}\n    - {kind: load, load: 0.3}\n",
        rb_dbc=restbus_dbc(),
        rb_log=GOOD_LOG,
    )
    scn = load_scenario(path)
    plan = network_plan(scn, tmp_path)
    assert plan is not None and (plan.bitrate, plan.data_bitrate) == (500_000, 2_000_000)
    assert len(check_network(scn, tmp_path)) == 3


def test_junk_restbus_dbc(tmp_path: Path) -> None:
    path = write(
        tmp_path, TIMED + "  restbus:\n    - {kind: dbc, dbc_file: rb.dbc}\n", rb_dbc="BO_ ~~\n"
    )
    msg = problem(path)
    assert msg.startswith(f"{tmp_path / 'rb.dbc'}: bus.restbus[0].dbc_file: expected a DBC file")


def test_dbc_without_cycle_times(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        TIMED + "  restbus:\n    - {kind: dbc, dbc_file: rb.dbc}\n",
        rb_dbc=restbus_dbc(cycles=False),
    )
    assert "expected messages with a GenMsgCycleTime > 0, got none of 5" in problem(path)


@pytest.mark.parametrize(
    ("body", "why"),
    [
        ("(1.0) vcan0 123#00\nnot a frame at all\n", "expected a candump -L frame at line 2"),
        ("(1.0) vcan0 321#00\n", "expected a log of at least 2 frames"),
        ("", "expected a log of at least 2 frames"),
        ("(1.0) vcan0 321#" + "0" * 9000 + "\n", "expected a log line of at most 4096 characters"),
    ],
)
def test_junk_restbus_log(tmp_path: Path, body: str, why: str) -> None:
    path = write(tmp_path, TIMED + "  restbus:\n    - {kind: log, log_file: rb.log}\n", rb_log=body)
    msg = problem(path)
    assert msg.startswith(f"{tmp_path / 'rb.log'}: bus.restbus[0].log_file: ")
    assert why in msg


def test_a_missing_restbus_file_is_refused_when_the_scenario_loads(tmp_path: Path) -> None:
    path = write(tmp_path, TIMED + "  restbus:\n    - {kind: log, log_file: nope.log}\n")
    with pytest.raises(ScenarioError, match=r"bus\.restbus\[0\]\.log_file: expected an existing"):
        load_scenario(path)
    path = write(tmp_path, TIMED + "  restbus:\n    - {kind: dbc, dbc_file: ../../etc/x.dbc}\n")
    with pytest.raises(ScenarioError, match=r"bus\.restbus\[0\]\.dbc_file: expected a path inside"):
        load_scenario(path)


def test_identifier_clashing_with_the_bench(tmp_path: Path) -> None:
    clash = 'BO_ 160 Mine: 8 ECM\n SG_ X : 0|8@1+ (1,0) [0|255] "" Vector__XXX\n'
    path = write(
        tmp_path,
        TIMED + "  restbus:\n    - {kind: dbc, dbc_file: rb.dbc}\n",
        rb_dbc=restbus_dbc(clash + 'BA_ "GenMsgCycleTime" BO_ 160 10;'),
    )
    msg = problem(path)
    assert "bus.restbus[0].dbc_file: expected identifiers nobody else sends" in msg
    assert "0x0A0, which the bench's DBC (VCU_TargetAngle) sends too" in msg
    log = "(0.0) vcan0 320#00\n(0.1) vcan0 121#00\n"  # 0x121: VEH_Position
    path = write(tmp_path, TIMED + "  restbus:\n    - {kind: log, log_file: rb.log}\n", rb_log=log)
    assert "0x121, which the bench's DBC (VEH_Position) sends too" in problem(path)


def test_identifier_clashing_between_items(tmp_path: Path) -> None:
    log = "(0.0) vcan0 500#00\n(0.1) vcan0 501#00\n"  # 0x500: TCM_Gear of rb.dbc
    path = write(
        tmp_path,
        TIMED + "  restbus:\n    - {kind: dbc, dbc_file: rb.dbc}\n"
        "    - {kind: log, log_file: rb.log}\n",
        rb_dbc=restbus_dbc(),
        rb_log=log,
    )
    msg = problem(path)
    assert msg.startswith(f"{tmp_path / 'rb.log'}: bus.restbus[1].log_file: ")
    assert "0x500, which bus.restbus[0] sends too" in msg


def test_a_load_range_with_no_free_identifier(tmp_path: Path) -> None:
    path = write(
        tmp_path, TIMED + "  restbus:\n    - {kind: load, load: 0.1, id_min: 160, id_max: 161}\n"
    )
    msg = problem(path)
    assert msg.startswith(f"{path}: bus.restbus[0].id_min: expected a range with an identifier")


def test_a_restbus_that_fills_the_bus_alone(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        TIMED + "  restbus:\n    - {kind: load, load: 0.6}\n"
        "    - {kind: load, load: 0.5, id_min: 768, id_max: 1023}\n",
    )
    msg = problem(path)
    assert msg.startswith(f"{path}: bus.restbus: expected a restbus load below 1 at 500000 bit/s")
    assert "got 1.100 ([0] 0.600, [1] 0.500)" in msg
    fast = "(0.0) vcan0 321#0011223344556677\n(0.0002) vcan0 322#0011223344556677\n"
    path = write(tmp_path, TIMED + "  restbus:\n    - {kind: log, log_file: rb.log}\n", rb_log=fast)
    assert "bus.restbus: expected a restbus load below 1" in problem(path)


def test_a_log_of_too_many_identifiers(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(restbus_log, "MAX_LOG_IDS", 3)
    log = "".join(f"({i / 100:.2f}) vcan0 {0x300 + i:03X}#00\n" for i in range(5))
    path = write(tmp_path, TIMED + "  restbus:\n    - {kind: log, log_file: rb.log}\n", rb_log=log)
    assert "expected a log of at most 3 distinct identifiers, got more" in problem(path)


def _blf_bomb() -> bytes:
    """A BLF file whose one container inflates to 32 MiB of zeros (a few KiB on disk)."""
    body = zlib.compress(bytes(32 << 20), 9)
    container = struct.pack("<H6xL4x", 2, 32 << 20) + body
    obj = struct.pack("<4sHHLL", b"LOBJ", 16, 1, 16 + len(container), 10) + container
    header = bytearray(144)
    header[0:4] = b"LOGG"
    struct.pack_into("<L", header, 4, 144)
    return bytes(header) + obj + bytes(len(obj) % 4)


def test_a_blf_bomb_is_refused_without_inflating_it(tmp_path: Path) -> None:
    path = write(
        tmp_path, TIMED + "  restbus:\n    - {kind: log, log_file: rb.blf}\n", rb_blf=_blf_bomb()
    )
    assert (tmp_path / "rb.blf").stat().st_size < 100_000
    assert "a container inflates beyond 16777216 bytes" in problem(path)


@pytest.mark.parametrize(
    ("dbc", "timing", "field", "why"),
    [
        (bench_dbc(None, None), "{}", "bus.timing.bitrate", "expected a bit rate, or a Baudrate"),
        (bench_dbc(500000, 250000), "{}", "bus.timing.data_bitrate", "expected a data bit rate"),
        (bench_dbc(500000, None), "{data_bitrate: 250000}", "bus.timing.data_bitrate", ">= the"),
        (bench_dbc(0, None), "{}", "bus.timing.bitrate", "Baudrate attribute in (0, 1000000]"),
    ],
)
def test_bit_rates_from_the_bench_dbc(
    tmp_path: Path, dbc: str, timing: str, field: str, why: str
) -> None:
    path = write(tmp_path, f"  dbc_file: bench.dbc\n  timing: {timing}\n", bench_dbc=dbc)
    msg = problem(path)
    assert msg.startswith(f"{tmp_path / 'bench.dbc'}: {field}: ")
    assert why in msg


@pytest.mark.parametrize(
    ("bus", "field"),
    [
        ("  timing: {bitrate: 0}\n", "bus.timing.bitrate"),
        ("  timing: {bitrate: 5000000}\n", "bus.timing.bitrate"),
        ("  timing: {bitrate: 500000, data_bitrate: 250000}\n", "bus.timing"),
        ("  timing: {data_bitrate: 0}\n", "bus.timing.data_bitrate"),
        (TIMED + "  restbus:\n    - {kind: load, load: 0}\n", "bus.restbus[0].load"),
        (TIMED + "  restbus:\n    - {kind: load, load: 1.0}\n", "bus.restbus[0].load"),
        (TIMED + "  restbus:\n    - {kind: dbc, dbc_file: rb.dbc}\n", "bus.restbus[0].dbc_file"),
        (TIMED + "  restbus:\n    - {kind: log, log_file: rb.log}\n", "bus.restbus[0].log_file"),
        (TIMED + "  restbus:\n    - {kind: log, log_file: gone.log}\n", "bus.restbus[0].log_file"),
    ],
)
@pytest.mark.parametrize("command", ["sim", "run"])
def test_cli_says_one_line_exits_2_and_writes_nothing(
    tmp_path: Path, command: str, bus: str, field: str
) -> None:
    path = write(tmp_path, bus, rb_dbc="junk ~~\n", rb_log="(1.0) vcan0 nonsense\n")
    before = sorted(p.name for p in tmp_path.iterdir())
    out = tmp_path / "out"
    args = [command, str(path), "--out", str(out), "--quiet"]
    res = CliRunner().invoke(app, [*args, *(["-i", "virtual"] if command == "run" else [])])
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), res.output
    assert re.search(rf"\S+: {re.escape(field)}: expected", lines[0]), lines[0]
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_cli_sim_builds_the_restbus_once(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """``hilbench sim`` runs the sources its check built: a restbus log is scanned once."""
    from hilbench.network import restbus as restbus_mod

    path = write(
        tmp_path, TIMED + "  restbus:\n    - {kind: log, log_file: rb.log}\n", rb_log=GOOD_LOG
    )
    scans: list[Path] = []
    real = restbus_log.read_log_source

    def counting(p: Path, *args: object) -> object:
        scans.append(p)
        return real(p, *args)  # type: ignore[arg-type]

    monkeypatch.setattr(restbus_mod, "read_log_source", counting)
    out = tmp_path / "out"
    res = CliRunner().invoke(app, ["sim", str(path), "--out", str(out), "--quiet"])
    assert res.exit_code == 0, res.output
    assert len(scans) == 1
    assert (out / "metrics.json").exists()


@pytest.mark.parametrize(
    ("sets", "why"),
    [
        (
            {"clock.mode": "realtime", "bus.external": ["vcu"]},
            "an external node's frames reach the host bus directly",
        ),
        (
            {"faults.outages": [{"start_s": 1.0, "duration_s": 0.5}]},
            "an outage is judged at the release time",
        ),
    ],
)
def test_run_refuses_bus_timing_it_does_not_model(
    tmp_path: Path, sets: dict[str, object], why: str
) -> None:
    """``hilbench run`` with ``bus.timing`` where the bench's nodes do not model it (an
    external node in realtime; lockstep beside outage windows) would run without it: refused
    in one line naming the field, exit 2, nothing written; the library's preflight refuses it
    too."""
    from hilbench.nodes.launcher import preflight

    path = write(tmp_path, TIMED)
    before = sorted(p.name for p in tmp_path.iterdir())
    out = tmp_path / "out"
    args = ["run", str(path), "-i", "virtual", "--out", str(out), "--quiet"]
    for key, value in sets.items():
        args += ["--set", f"{key}={json.dumps(value)}"]
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1, res.output
    assert lines[0].startswith(f"error: {path}: bus.timing: expected null"), lines[0]
    assert why in lines[0]
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    scn = load_scenario(path, overrides=sets)
    with pytest.raises(ScenarioError, match=r"bus\.timing: expected null"):
        preflight(scn, "virtual", "vcan0", tmp_path)
