"""Fuzz of the log readers: random candump-like lines through ``replay`` and ``export``.

Whatever the lines, each command either succeeds (exit 0, a complete output) or refuses with
exit 2 and one line ``error: ...`` -- never a traceback, never another exit code, never a
partial output file or directory left behind.  The lines are drawn around the real format:
stamps, interfaces, 3/8-digit and odd IDs, ``#``/``##``/``#R`` bodies of any length, hex and
non-hex data, and frames of a real bench log (so some examples decode to a run).
"""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from hilbench.bus.log import check_candump_line
from hilbench.cli.app import app
from tests.helpers import scenario_file

runner = CliRunner()
HEX = "0123456789ABCDEFabcdef"


@pytest.fixture(scope="module")
def bench(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Path, list[str]]]:
    base = tmp_path_factory.mktemp("fuzz")
    scn = scenario_file(base / "scn", duration=0.3)
    run = base / "run"
    res = runner.invoke(app, ["run", str(scn), "-i", "virtual", "-o", str(run), "-q"])
    assert res.exit_code == 0, res.output
    yield run / "scenario.yaml", (run / "bus.log").read_text().splitlines()


def _stamp() -> st.SearchStrategy[str]:
    good = st.builds(lambda s, us: f"({s}.{us:06d})", st.integers(0, 2**40), st.integers(0, 999999))
    return st.one_of(good, st.text(min_size=0, max_size=12))


def _ident() -> st.SearchStrategy[str]:
    return st.one_of(
        st.integers(0, 0x7FF).map(lambda i: f"{i:03X}"),
        st.integers(0, 0xFFF).map(lambda i: f"{i:03X}"),
        st.integers(0, 2**32 - 1).map(lambda i: f"{i:08X}"),
        st.text(alphabet=HEX + "xyz", min_size=0, max_size=10),
    )


def _body() -> st.SearchStrategy[str]:
    data = st.text(alphabet=HEX, min_size=0, max_size=140)
    return st.one_of(
        data.map(lambda d: "#" + d),
        st.tuples(st.sampled_from("0123F"), data).map(lambda t: "##" + t[0] + t[1]),
        st.sampled_from(["#R", "#R0", "#R8", "#R9", "#r", "##", "#", "#_", "#0011223344556677_9"]),
        st.text(min_size=0, max_size=20).map(lambda t: "#" + t),
    )


def _line(real: list[str]) -> st.SearchStrategy[str]:
    crafted = st.builds(
        lambda s, i, d, b: f"{s} {i}{d}{b}",
        _stamp(),
        st.sampled_from(["vcan0", "can1", "x", ""]).map(lambda n: n + " " if n else ""),
        _ident(),
        _body(),
    ).map(lambda x: x.replace("  ", " "))
    mutated = st.tuples(st.sampled_from(real), st.integers(0, 60), st.text(max_size=3)).map(
        lambda t: t[0][: t[1]] + t[2] + t[0][t[1] + len(t[2]) :]
    )
    return st.one_of(st.sampled_from(real), crafted, mutated, st.text(max_size=40))


def _lines(real: list[str]) -> st.SearchStrategy[list[str]]:
    return st.one_of(
        st.lists(_line(real), min_size=0, max_size=25),
        # a real log with a few lines replaced: decodes, unless a bad line is in it
        st.lists(st.tuples(st.integers(0, len(real) - 1), _line(real)), max_size=3).map(
            lambda edits: _edit(real, edits)
        ),
    )


def _edit(real: list[str], edits: list[tuple[int, str]]) -> list[str]:
    out = list(real)
    for i, line in edits:
        out[i] = line
    return out


def _assert_one_line_or_success(res_code: int, stderr: str, output: str) -> None:
    assert "Traceback" not in output, output
    assert res_code in (0, 2), (res_code, output)
    if res_code == 2:
        assert stderr.startswith("error: ") and stderr.count("\n") == 1, stderr


FUZZ = settings(
    max_examples=25,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_fuzz_replay_and_export(bench: tuple[Path, list[str]]) -> None:
    scenario, real = bench

    @FUZZ
    @given(lines=_lines(real), newline=st.booleans())
    def run(lines: list[str], newline: bool) -> None:
        with tempfile.TemporaryDirectory(prefix="hb-fuzz-") as tmp:
            d = Path(tmp)
            log = d / "bus.log"
            text = "\n".join(lines) + ("\n" if newline and lines else "")
            log.write_bytes(text.encode("utf-8", "surrogateescape"))
            shutil.copy(scenario, d / "scenario.yaml")
            res = runner.invoke(app, ["replay", str(log), "-q"])
            _assert_one_line_or_success(res.exit_code, res.stderr, res.output)
            out = d / "replay"
            if res.exit_code == 0:
                assert (out / "metrics.json").is_file() and (out / "trace.csv").is_file()
            else:
                assert not out.exists()
            csv_out = d / "x.csv"
            res = runner.invoke(app, ["export", str(log), "--to", "csv", "-o", str(csv_out), "-q"])
            _assert_one_line_or_success(res.exit_code, res.stderr, res.output)
            if res.exit_code == 0:
                # a complete file: the header and one row per frame of the log
                frames = sum(1 for ln in text.splitlines() if ln.strip())
                assert len(csv_out.read_text().splitlines()) == frames + 1
            else:
                assert not csv_out.exists()
            assert not [p for p in d.iterdir() if ".tmp-" in p.name]

    run()


@settings(max_examples=300, deadline=None)
@given(
    line=st.one_of(
        st.text(max_size=60),
        st.builds(lambda s, i, b: f"{s} vcan0 {i}{b}", _stamp(), _ident(), _body()),
    )
)
def test_a_line_the_checker_accepts_is_one_python_can_reads(line: str) -> None:
    """The strict checker never lets through a line the reader would choke on."""
    import io

    from can.io.canutils import CanutilsLogReader

    if "\n" in line or "\r" in line or check_candump_line(line) is not None:
        return
    with CanutilsLogReader(io.StringIO(line + "\n")) as reader:
        frames = list(reader)
    assert len(frames) == 1
    msg = frames[0]
    assert msg.arbitration_id <= (0x1FFFFFFF if msg.is_extended_id else 0x7FF)
    assert len(msg.data) <= (64 if msg.is_fd else 8)
