"""Bad input through every command: exit code of the rule, one line, nothing partial or stale.

The rule (docs/faults.md, "Exit codes"): anything the user gives that is wrong is exit 2 with
one line ``error: ...``; a failing environment is exit 1; Ctrl-C 130.  Every case here also
checks that the command left no partial output (no target directory or file, no temporary
``.NAME.tmp-*`` sibling) and that an existing run directory it refused is byte-for-byte what
it was.  Cases that would hang or take the machine's memory without their bound run under a
pytest timeout (the bound is checked before any work starts).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from typer.testing import CliRunner

from hilbench.cli.app import app
from tests.helpers import ROOT, scenario_file

runner = CliRunner()

GOOD_EXTRA = ""
SHORT = 0.4  # s of simulated time: 20 periods


# ------------------------------------------------------------------------------- helpers
def _snapshot(root: Path) -> dict[str, bytes]:
    if not root.exists():
        return {}
    if root.is_file():
        return {"": root.read_bytes()}
    return {
        str(p.relative_to(root)): (p.read_bytes() if p.is_file() else b"<dir>")
        for p in sorted(root.rglob("*"))
    }


def _leftovers(*dirs: Path) -> list[str]:
    out: list[str] = []
    for d in dirs:
        if d.is_dir():
            out += [p.name for p in d.iterdir() if ".tmp-" in p.name or ".old-" in p.name]
    return out


@dataclass
class Case:
    """One bad input: the arguments, the expected exit code and a phrase of the one line."""

    args: list[str]
    phrase: str
    code: int = 2
    absent: list[Path] = field(default_factory=list)
    unchanged: list[Path] = field(default_factory=list)
    stdin: bytes | None = None
    env: dict[str, str] = field(default_factory=dict)


def check(case: Case, monkeypatch: pytest.MonkeyPatch | None = None) -> str:
    before = {p: _snapshot(p) for p in case.unchanged}
    if monkeypatch is not None:
        for k, v in case.env.items():
            monkeypatch.setenv(k, v)
    res = runner.invoke(app, case.args, input=case.stdin)
    out = res.stdout + res.stderr
    assert "Traceback" not in out, out
    assert res.exit_code == case.code, (res.exit_code, out)
    err = res.stderr
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert case.phrase in err, (case.phrase, err)
    for p in case.absent:
        assert not p.exists(), f"{p} left behind"
    parents = {p.parent for p in case.absent + case.unchanged}
    assert not _leftovers(*parents), _leftovers(*parents)
    for p, snap in before.items():
        assert _snapshot(p) == snap, f"{p} changed"
    return err


# ------------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def world(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, Path]]:
    """A good scenario, a bench run (virtual bus) with its log, and a sim run."""
    base = tmp_path_factory.mktemp("world")
    scn = scenario_file(base / "scn", duration=SHORT)
    bench = base / "bench"
    res = runner.invoke(app, ["run", str(scn), "-i", "virtual", "-o", str(bench), "-q"])
    assert res.exit_code == 0, res.output
    sim = base / "sim"
    res = runner.invoke(app, ["sim", str(scn), "-o", str(sim), "-q", "--reproducible"])
    assert res.exit_code == 0, res.output
    tscn = scenario_file(base / "tscn", duration=3.0)  # reaches the lane change: f_error > 0
    yield {
        "base": base,
        "scn": scn,
        "tscn": tscn,
        "bench": bench,
        "log": bench / "bus.log",
        "sim": sim,
    }


@pytest.fixture
def w(world: dict[str, Path], tmp_path: Path) -> dict[str, Path]:
    """The world plus this test's own directory ``t`` and a copy of the bench run."""
    run = tmp_path / "run"
    shutil.copytree(world["bench"], run)
    return {**world, "t": tmp_path, "run": run, "runlog": run / "bus.log"}


def _scn(w: dict[str, Path], extra: str, name: str = "fault", **kw: float) -> Path:
    return scenario_file(w["t"] / "s", extra, name=name, duration=kw.get("duration", SHORT))


def _yaml_at(w: dict[str, Path], text: str) -> Path:
    """A scenario file from full YAML text (for fields the base scenario already sets)."""
    p = w["t"] / "s" / "scenario.yaml"
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(text, encoding="utf-8")
    return p


def _base_yaml(**over: object) -> str:
    fields: dict[str, object] = {
        "name": "fault",
        "seed": 3,
        "speed_kmh": 200.0,
        "ts_s": 0.02,
        "duration_s": SHORT,
        "controller": "{kind: mpc}",
        "delay": "{kind: gaussian, peak_ts: 3}",
    }
    fields.update(over)
    return "".join(f"{k}: {v}\n" for k, v in fields.items() if v is not None)


# ------------------------------------------------------------------- scenario ranges (sim)
#: (id, top-level key, its YAML value, field the message names) -- absurd but once accepted
ABSURD: list[tuple[str, str, str, str]] = [
    ("k1-1e308", "controller", "{kind: ampc, horizon: {k1: 1.0e+308}}", "horizon.k1"),
    ("b1-neg-1e308", "controller", "{kind: ampc, horizon: {b1: -1.0e+308}}", "horizon.b1"),
    ("k2-1e308", "controller", "{kind: ampc, horizon: {k2: 1.0e+308}}", "horizon.k2"),
    ("k3-1e308", "controller", "{kind: um-ampc, horizon: {k3: 1.0e+308}}", "horizon.k3"),
    ("b3-1e308", "controller", "{kind: ampc, horizon: {b3: 1.0e+308}}", "horizon.b3"),
    ("vx-ref-1e-320", "controller", "{horizon: {vx_ref_mps: 1.0e-320}}", "vx_ref_mps"),
    ("vx-ref-1e308", "controller", "{horizon: {vx_ref_mps: 1.0e+308}}", "vx_ref_mps"),
    ("curv-ref-tiny", "controller", "{horizon: {curvature_ref_per_m: 1.0e-300}}", "curvature"),
    ("tau-ref-tiny", "controller", "{horizon: {tau_ref_s: 1.0e-320}}", "tau_ref_s"),
    ("q-y-1e308", "controller", "{q_y: 1.0e+308}", "controller.q_y"),
    ("q-yaw-1e308", "controller", "{q_yaw: 1.0e+308}", "controller.q_yaw"),
    ("r-du-1e308", "controller", "{r_du: 1.0e+308}", "controller.r_du"),
    ("rho-1e308", "controller", "{rho: 1.0e+308}", "controller.rho"),
    ("sbw-cycle-1e300", "sbw", "{cycle_s: 1.0e+300}", "sbw.cycle_s"),
    ("sbw-phase-1e300", "sbw", "{phase_s: 1.0e+300}", "sbw.phase_s"),
    ("outage-start-1e300", "faults", "{outages: [{start_s: 1.0e+300}]}", "start_s"),
]

#: (id, delay block) replacing the base one
ABSURD_DELAY: list[tuple[str, str, str]] = [
    ("peak-s-1e300", "{kind: gaussian, peak_s: 1.0e+300}", "delay.peak_s"),
    ("peak-ts-1e300", "{kind: gaussian, peak_ts: 1.0e+300}", "delay.peak_ts"),
    ("mean-1e300", "{kind: gaussian, mean_s: 1.0e+300, std_s: 0.01}", "delay.mean_s"),
    ("std-1e300", "{kind: gaussian, mean_s: 0.01, std_s: 1.0e+300}", "delay.std_s"),
    ("scale-1e300", "{kind: exponential, scale_s: 1.0e+300}", "delay.scale_s"),
    ("constant-1e300", "{kind: constant, value_s: 1.0e+300}", "delay.value_s"),
    ("uniform-high-1e300", "{kind: uniform, low_s: 0, high_s: 1.0e+300}", "delay.high_s"),
]


@pytest.mark.parametrize(
    ("case", "key", "value", "phrase"), [pytest.param(*c, id=c[0]) for c in ABSURD]
)
def test_sim_refuses_absurd_ranges(
    w: dict[str, Path], case: str, key: str, value: str, phrase: str
) -> None:
    out = w["t"] / "out"
    path = _yaml_at(w, _base_yaml(**{key: value}))
    check(Case(["sim", str(path), "-o", str(out), "-q"], phrase, absent=[out]))


@pytest.mark.parametrize(
    ("case", "delay", "phrase"), [pytest.param(*c, id=c[0]) for c in ABSURD_DELAY]
)
def test_sim_refuses_absurd_delays(w: dict[str, Path], case: str, delay: str, phrase: str) -> None:
    out = w["t"] / "out"
    path = _yaml_at(w, _base_yaml(delay=delay))
    check(Case(["sim", str(path), "-o", str(out), "-q"], phrase, absent=[out]))


# ---------------------------------------------------------------------- periods (bounds)
@pytest.mark.timeout(60)
@pytest.mark.parametrize(
    ("case", "speed", "phrase"),
    [
        ("1e-6-kmh", "1.0e-6", "periods of the run"),
        ("1e-300-kmh", "1.0e-300", "periods of the run"),
        ("1e-320-kmh", "1.0e-320", "periods of the run"),
    ],
)
def test_periods_bound_before_work(w: dict[str, Path], case: str, speed: str, phrase: str) -> None:
    """1e-6 km/h asked for 1e11 periods (hours of CPU, then gigabytes of trace)."""
    path = _yaml_at(w, _base_yaml(speed_kmh=speed, duration_s=None))
    out = w["t"] / "out"
    err = check(Case(["sim", str(path), "-o", str(out), "-q"], phrase, absent=[out]))
    assert "HILBENCH_MAX_PERIODS" in err and "speed_kmh" in err
    check(Case(["run", str(path), "-o", str(out), "-q", "-i", "virtual"], phrase, absent=[out]))


@pytest.mark.timeout(60)
def test_periods_bound_is_the_env_value(
    w: dict[str, Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    out = w["t"] / "out"
    case = Case(
        ["sim", str(w["scn"]), "-o", str(out), "-q"],
        "periods of the run: 20 periods exceed the bound of 10",
        absent=[out],
        env={"HILBENCH_MAX_PERIODS": "10"},
    )
    check(case, monkeypatch)
    monkeypatch.setenv("HILBENCH_MAX_PERIODS", "ten")
    check(Case(["sim", str(w["scn"]), "-o", str(out), "-q"], "HILBENCH_MAX_PERIODS", absent=[out]))


# ----------------------------------------------------------------- run names and --out
NAMES = [
    ("slash", "a/b"),
    ("dotdot", "../../escaped"),
    ("dot", ".."),
    ("nul", "x\\0y"),
    ("rtl", "x\\u202Egnp.exe"),
    ("newline", "x\\ny"),
    ("tab-esc", "x\\ty\\x1b[31m"),
    ("empty", ""),
    ("dash", "--force"),
    ("long", "n" * 300),
]


@pytest.mark.parametrize(("case", "name"), NAMES, ids=[n for n, _ in NAMES])
def test_run_names_that_cannot_be_a_path_are_sanitised(
    w: dict[str, Path], monkeypatch: pytest.MonkeyPatch, case: str, name: str
) -> None:
    """No --out: the directory is runs/<name>-sim-<seed> with the name made one harmless
    path component, always inside runs/."""
    path = _yaml_at(w, _base_yaml(name=f'"{name}"'))
    cwd = w["t"] / "cwd"
    cwd.mkdir()
    monkeypatch.chdir(cwd)
    res = runner.invoke(app, ["sim", str(path), "-q"])
    assert res.exit_code == 0, res.output
    made = [p for p in cwd.rglob("*") if p.is_dir()]
    assert [p.parent for p in made] == [cwd, cwd / "runs"], made
    (run,) = (cwd / "runs").iterdir()
    assert run.name.endswith("-sim-3") and len(run.name) <= 110
    assert all(c.isalnum() or c in "._+-" for c in run.name), run.name
    assert not run.name.startswith((".", "-"))
    assert json.loads((run / "metrics.json").read_text())["complete"] is True
    assert not (w["t"] / "escaped").exists() and not (cwd.parent / "escaped").exists()


OUT_COMMANDS = ["sim", "run", "replay", "compare", "sweep", "tune"]


def _command(w: dict[str, Path], cmd: str, out: Path) -> list[str]:
    scn = str(w["scn"])
    sweep = w["t"] / "sweep.yaml"
    sweep.write_text(f"scenario: {w['scn']}\ngrid:\n  seed: [1]\n", encoding="utf-8")
    return {
        "sim": ["sim", scn, "-q"],
        "run": ["run", scn, "-q", "-i", "virtual"],
        "replay": ["replay", str(w["runlog"]), "-q"],
        "compare": ["compare", scn, "--seeds", "1", "--controllers", "mpc", "-j", "1", "-q"],
        "sweep": ["sweep", str(sweep), "-j", "1", "-q"],
        "tune": [
            "tune",
            scn,
            "--controller",
            "ampc",
            "-n",
            "1",
            "-p",
            "1",
            "--seeds",
            "1",
            "-j",
            "1",
        ],
    }[cmd] + ["-o", str(out)]


@pytest.mark.parametrize("cmd", OUT_COMMANDS)
def test_out_that_is_an_existing_file(w: dict[str, Path], cmd: str) -> None:
    out = w["t"] / "taken"
    out.write_text("not a directory\n")
    check(
        Case(_command(w, cmd, out), "expected a directory, got an existing file", unchanged=[out])
    )


@pytest.mark.parametrize("cmd", OUT_COMMANDS)
def test_out_below_a_file(w: dict[str, Path], cmd: str) -> None:
    f = w["t"] / "file"
    f.write_text("x\n")
    out = f / "sub"
    check(Case(_command(w, cmd, out), f"--out {out}: cannot create", unchanged=[f]))


@pytest.mark.parametrize("cmd", OUT_COMMANDS)
def test_out_that_cannot_be_written(w: dict[str, Path], cmd: str) -> None:
    """/proc refuses new directories even to root (a chmod would not stop root)."""
    out = Path("/proc/self/hilbench-out")
    check(Case(_command(w, cmd, out), "--out /proc/self/hilbench-out: cannot"))


@pytest.mark.parametrize("cmd", OUT_COMMANDS)
def test_out_holding_another_run_is_refused_without_force(w: dict[str, Path], cmd: str) -> None:
    """The old run stays exactly as it was (its metrics.json says complete: true)."""
    out = w["t"] / "old"
    shutil.copytree(w["bench"], out)
    check(Case(_command(w, cmd, out), "holds another run", unchanged=[out]))


@pytest.mark.parametrize("cmd", OUT_COMMANDS)
def test_out_with_force_refuses_a_directory_that_is_not_hilbench_output(
    w: dict[str, Path], cmd: str
) -> None:
    out = w["t"] / "home"
    out.mkdir()
    (out / "thesis.tex").write_text("precious\n")
    case = Case([*_command(w, cmd, out), "--force"], "not hilbench output", unchanged=[out])
    check(case)


@pytest.mark.parametrize("cmd", ["sim", "run", "replay"])
def test_out_symlink_and_working_directory(
    w: dict[str, Path], monkeypatch: pytest.MonkeyPatch, cmd: str
) -> None:
    target = w["t"] / "elsewhere"
    target.mkdir()
    link = w["t"] / "link"
    link.symlink_to(target)
    check(Case(_command(w, cmd, link), "symbolic link", unchanged=[target]))
    monkeypatch.chdir(w["t"])
    check(Case([*_command(w, cmd, Path(".")), "--force"], "working directory"))


def test_sim_into_an_earlier_bench_run_with_force_leaves_nothing_of_it(w: dict[str, Path]) -> None:
    """Before: bus.log and vcu.csv of the bench run stayed beside the new metrics, and
    replay then labelled the old frames with the new seed."""
    out = w["run"]
    res = runner.invoke(app, ["sim", str(w["scn"]), "-o", str(out), "-q", "--force"])
    assert res.exit_code == 0, res.output
    names = sorted(p.name for p in out.iterdir())
    assert names == ["metrics.json", "scenario.yaml", "settings.json", "trace.csv"]
    assert not _leftovers(out.parent)
    check(Case(["replay", str(out / "bus.log"), "-q"], "no such file"))


def test_crash_mid_run_leaves_the_old_run_whole(
    w: dict[str, Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    """A run that fails after it started writing leaves no half-new directory: the target
    keeps the earlier run (complete: true is true of every file in it)."""
    from hilbench.core.record import RunRecorder, StepRecord
    from hilbench.errors import HilbenchError

    real = RunRecorder.add
    calls = {"n": 0}

    def boom(self: RunRecorder, rec: StepRecord) -> None:
        calls["n"] += 1
        if calls["n"] == 5:
            raise HilbenchError("disk on fire")
        real(self, rec)

    monkeypatch.setattr(RunRecorder, "add", boom)
    out = w["t"] / "old"
    shutil.copytree(w["sim"], out)
    args = ["sim", str(w["scn"]), "-o", str(out), "-q", "--force"]
    check(Case(args, "disk on fire", code=1, unchanged=[out]))  # environment: exit 1
    assert _snapshot(out) == _snapshot(w["sim"])
    assert not _leftovers(out.parent)


def test_force_replaces_the_whole_directory(w: dict[str, Path]) -> None:
    out = w["t"] / "old"
    shutil.copytree(w["bench"], out)
    (out / "stray.txt").write_text("from an earlier life\n")
    res = runner.invoke(
        app, ["run", str(w["scn"]), "-o", str(out), "-q", "-i", "virtual", "--force"]
    )
    assert res.exit_code == 0, res.output
    assert not (out / "stray.txt").exists()
    assert json.loads((out / "metrics.json").read_text())["complete"] is True
    assert not _leftovers(out.parent)


# --------------------------------------------------------------------------- channels
@pytest.mark.parametrize(
    "channel", ["", "a/b", "x" * 16, "can 0", "..", "vcan0:1", "a\tb"], ids=repr
)
def test_channel_names_that_cannot_exist(w: dict[str, Path], channel: str) -> None:
    out = w["t"] / "out"
    args = ["run", str(w["scn"]), "-o", str(out), "-q", "-i", "virtual", "-c", channel]
    check(Case(args, "--channel: expected an interface name", absent=[out]))


def test_node_bad_channel_and_role(w: dict[str, Path]) -> None:
    check(Case(["node", "plant", str(w["scn"]), "-c", "a/b"], "--channel"))
    check(Case(["node", "brake", str(w["scn"])], "role: expected one of"))


# ------------------------------------------------------------------- malformed log lines
LINES: list[tuple[str, str, str]] = [
    # (id, bad line, phrase)
    ("odd-hex", "(1700000000.000000) vcan0 123#ABC", "odd number (3) of hex digits"),
    ("classic-12", "(1700000000.000000) vcan0 123#" + "00" * 12, "at most 8 data bytes"),
    ("classic-9", "(1700000000.000000) vcan0 123#" + "00" * 9, "at most 8 data bytes"),
    ("fd-13", "(1700000000.000000) vcan0 123##0" + "00" * 13, "a CAN FD length"),
    ("fd-65", "(1700000000.000000) vcan0 123##0" + "00" * 65, "a CAN FD length"),
    ("fd-no-flags", "(1700000000.000000) vcan0 123##", "CAN FD flags digit"),
    ("id-12-bit", "(1700000000.000000) vcan0 800#00", "outside 11 bits"),
    ("id-fff", "(1700000000.000000) vcan0 FFF#00", "outside 11 bits"),
    ("id-30-bit", "(1700000000.000000) vcan0 40000000#00", "outside 29 bits"),
    ("id-32-bit", "(1700000000.000000) vcan0 FFFFFFFF#00", "outside 29 bits"),
    ("id-5-digits", "(1700000000.000000) vcan0 12345#00", "3-digit (11-bit) or 8-digit"),
    ("non-hex", "(1700000000.000000) vcan0 123#ZZ", "expected hex data"),
    ("no-stamp", "vcan0 123#00", "expected '(SECONDS.MICROSECONDS)"),
    ("no-iface", "(1700000000.000000) 123#00", "expected '(SECONDS.MICROSECONDS)"),
    ("remote-dlc-9", "(1700000000.000000) vcan0 123#R9", "remote frame"),
    ("text", "hello world", "expected '(SECONDS.MICROSECONDS)"),
    ("binary", "\x00\x01\x02garbage", "expected '(SECONDS.MICROSECONDS)"),
    ("dlc-suffix", "(1700000000.000000) vcan0 123#0011223344556677_C", "expected hex data"),
]


def _log_with(w: dict[str, Path], bad: str, at: int = 5) -> Path:
    lines = w["log"].read_text().splitlines(keepends=True)
    lines.insert(at - 1, bad + "\n")
    p = w["t"] / "bad" / "bus.log"
    p.parent.mkdir(parents=True, exist_ok=True)
    shutil.copy(w["bench"] / "scenario.yaml", p.parent / "scenario.yaml")
    p.write_text("".join(lines), encoding="utf-8", errors="surrogateescape")
    return p


@pytest.mark.parametrize(("case", "line", "phrase"), [pytest.param(*c, id=c[0]) for c in LINES])
def test_replay_malformed_lines_name_the_line(
    w: dict[str, Path], case: str, line: str, phrase: str
) -> None:
    log = _log_with(w, line, at=7)
    out = w["t"] / "rep"
    err = check(Case(["replay", str(log), "-o", str(out), "-q"], phrase, absent=[out]))
    assert f"{log}: line 7: " in err


@pytest.mark.parametrize(("case", "line", "phrase"), [pytest.param(*c, id=c[0]) for c in LINES])
def test_export_malformed_lines_name_the_line(
    w: dict[str, Path], case: str, line: str, phrase: str
) -> None:
    log = _log_with(w, line, at=3)
    out = w["t"] / "x.csv"
    err = check(Case(["export", str(log), "--to", "csv", "-o", str(out)], phrase, absent=[out]))
    assert "line 3: " in err


# ------------------------------------------------------------------ replay: what it reads
def _replay_dir(w: dict[str, Path], content: str | bytes, scenario: str | None = None) -> Path:
    d = w["t"] / "r"
    d.mkdir(exist_ok=True)
    log = d / "bus.log"
    if isinstance(content, bytes):
        log.write_bytes(content)
    else:
        log.write_text(content)
    (d / "scenario.yaml").write_text(
        scenario if scenario is not None else (w["bench"] / "scenario.yaml").read_text()
    )
    return log


def _reversed(w: dict[str, Path]) -> str:
    return "".join(reversed(w["log"].read_text().splitlines(keepends=True)))


def _ts(w: dict[str, Path], ts: str) -> str:
    return (w["bench"] / "scenario.yaml").read_text().replace("ts_s: 0.02", f"ts_s: {ts}")


def _bad_crc(w: dict[str, Path]) -> str:
    return "".join(ln[:-3] + "00\n" for ln in w["log"].read_text().splitlines(True))


#: (id, log and scenario text, phrase of replay, phrase of watch)
REPLAY_LOGS: list[tuple[str, Callable[[dict[str, Path]], tuple[str, str | None]], str, str]] = [
    ("empty", lambda w: ("", None), "no decodable period in 0 frames", "no decodable period"),
    ("blank-lines", lambda w: ("\n\n\n", None), "no decodable period in 0", "no decodable"),
    (
        "unknown-ids",
        lambda w: ("(1700000000.000000) vcan0 7FF#00\n" * 50, None),
        "50 foreign",
        "50 foreign",
    ),
    ("ours-bad-crc", lambda w: (_bad_crc(w), None), "bad CRC, 0 implausible", "no decodable"),
    ("reversed", lambda w: (_reversed(w), None), "fail their CRC", "fail their CRC"),
    ("ts-half", lambda w: (w["log"].read_text(), _ts(w, "0.01")), "ts_s = 0.01 s", "0.01 s"),
    ("ts-double", lambda w: (w["log"].read_text(), _ts(w, "0.04")), "ts_s = 0.04 s", "0.04 s"),
    ("ts-triple", lambda w: (w["log"].read_text(), _ts(w, "0.06")), "does not match", "match"),
]


@pytest.mark.parametrize(
    ("case", "make", "phrase", "watch_phrase"), [pytest.param(*c, id=c[0]) for c in REPLAY_LOGS]
)
def test_replay_and_watch_refuse_a_log_that_holds_no_run(
    w: dict[str, Path],
    case: str,
    make: Callable[[dict[str, Path]], tuple[str, str | None]],
    phrase: str,
    watch_phrase: str,
) -> None:
    content, scenario = make(w)
    log = _replay_dir(w, content, scenario)
    out = log.parent / "replay"
    check(Case(["replay", str(log), "-q"], phrase, absent=[out]))
    check(Case(["watch", str(log.parent), "--once"], watch_phrase))
    check(Case(["watch", str(log.parent), "--json", "--idle-timeout", "0"], watch_phrase))


def test_watch_without_a_log(w: dict[str, Path]) -> None:
    (w["run"] / "bus.log").unlink()
    check(Case(["watch", str(w["run"]), "--once"], "bus.log: expected the run's candump log"))


VCU_JUNK = [
    ("empty", "", "expected a vcu.csv with columns"),
    ("header-only-wrong", "a,b,c\n1,2,3\n", "missing k, np"),
    ("not-a-number", None, "line 3: expected a vcu.csv row"),
    ("binary", b"\xff\xfe\x00junk", "expected a vcu.csv"),
    ("fifo", "FIFO", "pipe, device or socket"),
]


@pytest.mark.timeout(60)
@pytest.mark.parametrize(("case", "content", "phrase"), VCU_JUNK, ids=[c[0] for c in VCU_JUNK])
def test_replay_junk_vcu_csv_beside_the_log(
    w: dict[str, Path], case: str, content: str | bytes | None, phrase: str
) -> None:
    vcu = w["run"] / "vcu.csv"
    if content is None:
        lines = vcu.read_text().splitlines(keepends=True)
        lines[2] = "x" + lines[2]
        vcu.write_text("".join(lines))
    elif content == "FIFO":
        vcu.unlink()
        os.mkfifo(vcu)
    elif isinstance(content, bytes):
        vcu.write_bytes(content)
    else:
        vcu.write_text(content)
    out = w["run"] / "replay"
    check(Case(["replay", str(w["runlog"]), "-q"], phrase, absent=[out]))


@pytest.mark.timeout(60)
def test_replay_log_that_is_a_fifo_directory_or_missing(w: dict[str, Path]) -> None:
    fifo = w["run"] / "fifo.log"
    os.mkfifo(fifo)
    out = w["run"] / "replay"
    check(Case(["replay", str(fifo), "-q"], "pipe, device or socket", absent=[out]))
    check(Case(["replay", str(w["run"]), "-q"], "got a directory", absent=[out]))
    check(Case(["replay", str(w["run"] / "none.log"), "-q"], "no such file", absent=[out]))
    check(Case(["replay", str(w["runlog"]), "-s", str(w["t"] / "no.yaml"), "-q"], "no.yaml"))


@pytest.mark.timeout(60)
def test_log_size_bound(w: dict[str, Path], monkeypatch: pytest.MonkeyPatch) -> None:
    big = w["run"] / "big.log"
    text = w["log"].read_text()
    big.write_text(text * (1 + (1 << 20) // len(text)))
    env = {"HILBENCH_MAX_LOG_MB": "1"}
    out = w["run"] / "replay"
    check(
        Case(["replay", str(big), "-q"], "HILBENCH_MAX_LOG_MB", absent=[out], env=env), monkeypatch
    )
    x = w["t"] / "big.csv"
    check(Case(["export", str(big), "--to", "csv", "-o", str(x)], "exceeds the bound", absent=[x]))
    check(
        Case(
            ["export", "-", "--to", "csv", "-o", str(x)],
            "exceeds the bound",
            absent=[x],
            stdin=big.read_bytes(),
        )
    )


# ---------------------------------------------------------------------------- export
@pytest.mark.timeout(60)
def test_export_empty_inputs_are_errors_not_header_only_files(w: dict[str, Path]) -> None:
    empty = w["t"] / "empty.log"
    empty.write_text("")
    for to in ("csv", "asc", "blf"):
        out = w["t"] / f"e.{to}"
        check(Case(["export", str(empty), "--to", to, "-o", str(out)], "no frames", absent=[out]))
    out = w["t"] / "stdin.csv"
    check(
        Case(
            ["export", "-", "--to", "csv", "-o", str(out)],
            "stdin: no frames",
            absent=[out],
            stdin=b"",
        )
    )
    fifo = w["t"] / "nobody.fifo"
    os.mkfifo(fifo)  # nobody writes to it: reads as empty instead of hanging
    out = w["t"] / "f.csv"
    check(Case(["export", str(fifo), "--to", "csv", "-o", str(out)], "no frames", absent=[out]))


def test_export_bad_outputs(w: dict[str, Path]) -> None:
    log = str(w["runlog"])
    d = w["t"] / "adir"
    d.mkdir()
    check(Case(["export", log, "--to", "csv", "-o", str(d)], "expected a file, got a directory"))
    missing = w["t"] / "nodir" / "x.csv"
    check(Case(["export", log, "--to", "csv", "-o", str(missing)], "existing directory"))
    check(Case(["export", log, "--to", "csv", "-o", log], "overwrite the input"))
    check(Case(["export", str(w["run"]), "--to", "csv"], "got a directory"))


@pytest.mark.timeout(60)
def test_export_dbc_fifo_and_size(w: dict[str, Path], monkeypatch: pytest.MonkeyPatch) -> None:
    fifo = w["t"] / "db.dbc"
    os.mkfifo(fifo)
    out = w["t"] / "x.asc"
    args = ["export", str(w["runlog"]), "--to", "asc", "-o", str(out), "--dbc", str(fifo)]
    check(Case(args, "pipe, device or socket", absent=[out]))
    big = w["t"] / "big.dbc"
    big.write_text((ROOT / "dbc" / "hilbench.dbc").read_text() + " " * (2 << 20))
    args = ["export", str(w["runlog"]), "--to", "asc", "-o", str(out), "--dbc", str(big)]
    check(
        Case(args, "HILBENCH_MAX_DBC_MB", absent=[out], env={"HILBENCH_MAX_DBC_MB": "1"}),
        monkeypatch,
    )


@pytest.mark.slow
def test_export_reads_a_pipe_once(w: dict[str, Path]) -> None:
    """stdin, /dev/stdin and <(...) give the full file (before: a header-only file, exit 0)."""
    frames = len(w["log"].read_text().splitlines())
    hb = [sys.executable, "-m", "hilbench"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    for i, how in enumerate(("-", "/dev/stdin", "<(cat {log})")):
        out = w["t"] / f"p{i}.csv"
        src = how.format(log=w["log"])
        cmd = " ".join([*hb, "export", src, "--to", "csv", "-o", str(out), "-q"])
        if not how.startswith("<"):
            cmd = f"cat {w['log']} | {cmd}"
        res = subprocess.run(
            ["bash", "-c", cmd], env=env, capture_output=True, text=True, check=False
        )
        assert res.returncode == 0, res.stderr
        assert len(out.read_text().splitlines()) == frames + 1, how  # header + every frame


# ----------------------------------------------------------------------- compare / sweep
@pytest.mark.timeout(60)
@pytest.mark.parametrize(
    ("case", "extra", "phrase"),
    [
        ("seeds-1e9", ["--seeds", "1000000000"], "HILBENCH_MAX_RUNS"),
        ("seeds-1e15", ["--seeds", "1000000000000000"], "exceed the bound"),
        ("seeds-0", ["--seeds", "0"], "--seeds: expected an integer >= 1"),
        ("peak-1e308", ["--peaks", "1e308", "--seeds", "1"], "delay.peak_ts"),
        ("bad-controller", ["--controllers", "pid"], "--controllers"),
        ("bad-distribution", ["--distributions", "cauchy"], "--distributions"),
    ],
)
def test_compare_bad_matrix(w: dict[str, Path], case: str, extra: list[str], phrase: str) -> None:
    out = w["t"] / "cmp"
    check(
        Case(
            ["compare", str(w["scn"]), *extra, "-o", str(out), "-q", "-j", "1"],
            phrase,
            absent=[out],
        )
    )


def _sweep(w: dict[str, Path], body: str) -> Path:
    p = w["t"] / "sw.yaml"
    p.write_text(f"scenario: {w['scn']}\n{body}", encoding="utf-8")
    return p


SWEEPS = [
    (
        "grid-1e12",
        "grid:\n"
        + "".join(
            f"  {k}: [{', '.join(str(v) for v in vals)}]\n"
            for k, vals in (
                ("seed", range(100)),
                ("speed_kmh", [100 + i for i in range(100)]),
                ("controller.q_y", [1000 + i for i in range(100)]),
                ("controller.q_yaw", [1000 + i for i in range(100)]),
                ("controller.r_du", [1e5 + i for i in range(100)]),
                ("controller.rho", [1e5 + i for i in range(100)]),
            )
        ),
        "1,000,000,000,000",
    ),
    (
        "replicates",
        "grid:\n  seed: [" + ", ".join(map(str, range(200))) + "]\nreplicates: 1000\n",
        "seed is swept",
    ),
    (
        "random-int-empty",
        "random:\n  seed: {low: 0.2, high: 0.8, integer: true}\nsamples: 3\n",
        "an integer range must hold an integer",
    ),
    (
        "random-overflow",
        "random:\n  speed_kmh: {low: -1.0e+308, high: 1.0e+308}\nsamples: 3\n",
        "overflows",
    ),
    ("random-empty", "random:\n  speed_kmh: {low: 5, high: 5}\nsamples: 3\n", "low must be below"),
    (
        "link-overflow",
        "grid:\n  speed_kmh: [100]\nlink:\n  controller.q_y: {from: speed_kmh, scale: 1.0e+308}\n",
        "overflows",
    ),
    ("link-nan-source", "grid:\n  name: [a]\nlink:\n  seed: {from: name}\n", "not a number"),
    ("not-a-mapping", "- 1\n", "expected a mapping"),
]


@pytest.mark.timeout(60)
@pytest.mark.parametrize(("case", "body", "phrase"), SWEEPS, ids=[s[0] for s in SWEEPS])
def test_sweep_bad_files(w: dict[str, Path], case: str, body: str, phrase: str) -> None:
    out = w["t"] / "swout"
    path = _sweep(w, body) if case != "not-a-mapping" else w["t"] / "nm.yaml"
    if case == "not-a-mapping":
        path.write_text(body)
    check(Case(["sweep", str(path), "-o", str(out), "-q", "-j", "1"], phrase, absent=[out]))


@pytest.mark.timeout(60)
def test_sweep_file_that_is_a_fifo(w: dict[str, Path]) -> None:
    fifo = w["t"] / "sweep.yaml"
    os.mkfifo(fifo)
    out = w["t"] / "swout"
    check(Case(["sweep", str(fifo), "-o", str(out), "-q"], "expected a regular file", absent=[out]))


# ----------------------------------------------------------------------------- tune
def _ckpt(w: dict[str, Path], doc: object | str) -> Path:
    p = w["t"] / "ck" / "checkpoint.json"
    p.parent.mkdir(exist_ok=True)
    p.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    return p


@pytest.fixture(scope="module")
def real_checkpoint(world: dict[str, Path]) -> dict[str, object]:
    out = world["base"] / "tuned"
    args = [
        "tune",
        str(world["tscn"]),
        "--controller",
        "ampc",
        "-n",
        "1",
        "-p",
        "2",
        "--seeds",
        "1",
    ]
    args += ["-j", "1", "-q"]
    res = runner.invoke(app, [*args, "-o", str(out), "--no-svg"])
    if res.exit_code != 0 and "matplotlib" in res.output:  # pragma: no cover - base install
        pytest.skip("needs matplotlib for the tune report")
    assert res.exit_code == 0, res.output
    return dict(json.loads((out / "checkpoint.json").read_text()))


def _resume(w: dict[str, Path], ck: Path) -> list[str]:
    return [
        "tune",
        str(w["tscn"]),
        "--controller",
        "ampc",
        "-n",
        "2",
        "-p",
        "2",
        "--seeds",
        "1",
        "-j",
        "1",
        "-q",
        "--resume",
        "--checkpoint",
        str(ck),
        "-o",
        str(ck.parent / "out"),
    ]


CKPTS: list[tuple[str, Callable[[dict[str, object]], object], str]] = [
    ("no-state", lambda d: {**d, "state": {}}, "malformed checkpoint state (no 'rng_state')"),
    (
        "state-no-rng",
        lambda d: {
            **d,
            "state": {
                k: v
                for k, v in dict(d["state"]).items()  # type: ignore[call-overload]
                if k != "rng_state"
            },
        },
        "no 'rng_state'",
    ),
    (
        "state-bad-shape",
        lambda d: {**d, "state": {**dict(d["state"]), "v": [[1.0]]}},  # type: ignore[call-overload]
        "inconsistent shape: v",
    ),
    (
        "state-bad-rng",
        lambda d: {**d, "state": {**dict(d["state"]), "rng_state": "x"}},  # type: ignore[call-overload]
        "malformed checkpoint state",
    ),
    ("no-meta", lambda d: {**d, "meta": None}, "malformed checkpoint"),
    (
        "no-reference",
        lambda d: {**d, "meta": {**dict(d["meta"]), "reference": {}}},  # type: ignore[call-overload]
        "no reference evaluation",
    ),
    ("wrong-kind", lambda d: {**d, "kind": "x"}, "not a hilbench tune checkpoint"),
    ("truncated", lambda d: json.dumps(d)[:100], "cannot read checkpoint"),
    ("a-list", lambda d: "[1, 2]", "is not a hilbench tune checkpoint"),
]


@pytest.mark.parametrize(("case", "mutate", "phrase"), CKPTS, ids=[c[0] for c in CKPTS])
def test_tune_checkpoints_that_parse_but_lack_state(
    w: dict[str, Path],
    real_checkpoint: dict[str, object],
    case: str,
    mutate: Callable[[dict[str, object]], object],
    phrase: str,
) -> None:
    ck = _ckpt(w, mutate(json.loads(json.dumps(real_checkpoint))))
    check(Case(_resume(w, ck), phrase, absent=[ck.parent / "out"]))


@pytest.mark.timeout(60)
@pytest.mark.parametrize(
    ("case", "extra", "phrase"),
    [
        ("pso-seed-negative", ["--pso-seed", "-1"], "--pso-seed: expected an integer >= 0"),
        ("particles-0", ["--particles", "0"], "--particles"),
        ("iterations-0", ["--iterations", "0"], "--iterations"),
        ("seeds-0", ["--seeds", "0"], "--seeds"),
        ("runs-bound", ["--paper", "--seeds", "20"], "HILBENCH_MAX_RUNS"),
        ("time-mode", ["--time", "cpu"], "--time"),
        ("resume-missing", ["--resume"], "does not exist"),
    ],
)
def test_tune_bad_settings(w: dict[str, Path], case: str, extra: list[str], phrase: str) -> None:
    out = w["t"] / "tune"
    args = ["tune", str(w["scn"]), "--controller", "ampc", *extra, "-o", str(out), "-q"]
    check(Case([*args, "-j", "1"], phrase, absent=[out]))


# ----------------------------------------------------------------------------- report
REPORTS: list[tuple[str, str, str | bytes | None, str]] = [
    ("metrics-truncated", "metrics.json", '{"complete": tr', "expected valid JSON"),
    ("metrics-list", "metrics.json", "[]", "expected a JSON object"),
    ("metrics-empty", "metrics.json", "", "expected valid JSON"),
    ("metrics-binary", "metrics.json", b"\xff\xfe", "expected UTF-8"),
    ("results-truncated", "results.json", '{"kind": "hilbench.sweep", "runs": [', "valid JSON"),
    ("results-lacking", "results.json", '{"kind": "hilbench.compare"}', "lacks what a report"),
    ("results-kind", "results.json", '{"kind": "x"}', "unknown kind"),
    ("tune-truncated", "tune.json", '{"best": {', "expected valid JSON"),
    ("tune-lacking", "tune.json", "{}", "lacks what a report needs"),
    ("trace-junk", "trace.csv", "k,t_s\n0,zero\n", "line 2: expected numbers"),
    ("trace-short-row", "trace.csv", None, "cells"),
]


@pytest.mark.parametrize(
    ("case", "name", "content", "phrase"), REPORTS, ids=[r[0] for r in REPORTS]
)
def test_report_on_broken_files(
    w: dict[str, Path], case: str, name: str, content: str | bytes | None, phrase: str
) -> None:
    run = w["t"] / "rd"
    shutil.copytree(w["sim"], run)
    p = run / name
    if content is None:
        lines = p.read_text().splitlines(keepends=True)
        p.write_text("".join(lines[:3]) + "1,2\n")
    elif isinstance(content, bytes):
        p.write_bytes(content)
    else:
        p.write_text(content)
    check(Case(["report", str(run), "--no-svg"], phrase, absent=[run / "report.html"]))


def test_report_not_a_directory(w: dict[str, Path]) -> None:
    check(Case(["report", str(w["log"])], "expected a directory"))
    check(Case(["report", str(w["t"] / "none")], "expected a directory"))


# ------------------------------------------------------------------------- trace / DBC
@pytest.mark.timeout(60)
def test_delay_trace_fifo_and_size(w: dict[str, Path], monkeypatch: pytest.MonkeyPatch) -> None:
    d = w["t"] / "s"
    d.mkdir(parents=True, exist_ok=True)
    os.mkfifo(d / "fifo.txt")
    path = _yaml_at(w, _base_yaml(delay="{kind: trace, trace_file: fifo.txt}"))
    out = w["t"] / "out"
    check(Case(["sim", str(path), "-o", str(out), "-q"], "delay.trace_file", absent=[out]))
    (d / "big.txt").write_text("0.01\n" * 500_000)  # 2.4 MiB
    path = _yaml_at(w, _base_yaml(delay="{kind: trace, trace_file: big.txt}"))
    case = Case(
        ["sim", str(path), "-o", str(out), "-q"],
        "HILBENCH_MAX_FILE_MB",
        absent=[out],
        env={"HILBENCH_MAX_FILE_MB": "1"},
    )
    check(case, monkeypatch)


@pytest.mark.timeout(60)
def test_scenario_dbc_fifo_and_size(w: dict[str, Path], monkeypatch: pytest.MonkeyPatch) -> None:
    d = w["t"] / "s"
    d.mkdir(parents=True, exist_ok=True)
    os.mkfifo(d / "fifo.dbc")
    out = w["t"] / "out"
    path = _scn(w, "bus:\n  dbc_file: fifo.dbc\n")
    check(
        Case(
            ["sim", str(path), "-o", str(out), "-q", "--bus-quantisation"],
            "bus.dbc_file",
            absent=[out],
        )
    )
    (d / "big.dbc").write_text((ROOT / "dbc" / "hilbench.dbc").read_text() + " " * (2 << 20))
    path = _scn(w, "bus:\n  dbc_file: big.dbc\n")
    case = Case(
        ["run", str(path), "-o", str(out), "-q", "-i", "virtual"],
        "HILBENCH_MAX_DBC_MB",
        absent=[out],
        env={"HILBENCH_MAX_DBC_MB": "1"},
    )
    check(case, monkeypatch)


def test_schema_out_that_is_a_directory(w: dict[str, Path]) -> None:
    check(Case(["schema", "-o", str(w["t"])], "cannot write"))


# ------------------------------------------------------------------- memory, shown flat
def _sparse(path: Path, mib: int) -> Path:
    with path.open("wb") as fh:  # a sparse file: no disk, but its size is what a reader sees
        fh.truncate(mib << 20)
    return path


@pytest.mark.slow
@pytest.mark.timeout(120)
def test_memory_stays_flat_for_inputs_that_would_blow_up(w: dict[str, Path]) -> None:
    """Before the bounds: a 100 MB delay trace took 2.3 GB, ``compare --seeds 1e9`` built 1e10
    tasks, a 1e12-point sweep grid was built point by point.  Now each is refused before the
    work, with the Python heap peak (tracemalloc) under 64 MiB for all of them together."""
    import tracemalloc

    d = w["t"] / "s"
    d.mkdir(parents=True, exist_ok=True)
    _sparse(d / "trace.txt", 100)
    _sparse(d / "huge.dbc", 100)
    log = _sparse(w["t"] / "huge.log", 3000)  # 3 GB > the 2 GiB log bound
    shutil.copy(w["bench"] / "scenario.yaml", w["t"] / "scenario.yaml")
    grid = "grid:\n" + "".join(
        f"  {k}: [{', '.join(str(1000 + i) for i in range(1000))}]\n"
        for k in ("controller.q_y", "controller.q_yaw", "controller.rho", "controller.r_du")
    )
    sweep = _sweep(w, grid)  # 1e12 points
    cases = [
        Case(
            ["sim", str(_yaml_at(w, _base_yaml(delay="{kind: trace, trace_file: trace.txt}")))],
            "exceeds the bound of 16 MiB",
        ),
        Case(["compare", str(w["scn"]), "--seeds", "1000000000", "-q"], "HILBENCH_MAX_RUNS"),
        Case(["sweep", str(sweep), "-q"], "1,000,000,000,000"),
        Case(["replay", str(log), "-q"], "HILBENCH_MAX_LOG_MB"),
        Case(["export", str(log), "--to", "csv", "-o", str(w["t"] / "x.csv")], "2048 MiB"),
        Case(
            [
                "export",
                str(w["runlog"]),
                "--to",
                "asc",
                "-o",
                str(w["t"] / "y.asc"),
                "--dbc",
                str(d / "huge.dbc"),
            ],
            "HILBENCH_MAX_DBC_MB",
        ),
    ]
    tracemalloc.start()
    try:
        for case in cases:
            check(case)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    print(f"python heap peak over the six refusals: {peak / 2**20:.1f} MiB")
    assert peak < 64 << 20, f"peak {peak / 2**20:.1f} MiB"


@pytest.mark.parametrize("cmd", ["sim", "replay"])
def test_without_out_a_second_run_goes_beside_the_first(
    w: dict[str, Path], monkeypatch: pytest.MonkeyPatch, cmd: str
) -> None:
    """No --out twice: both runs are kept (the second in <default>-2), nothing is refused;
    --force writes the default itself again."""
    cwd = w["t"] / "again"
    cwd.mkdir()
    monkeypatch.chdir(cwd)
    if cmd == "sim":
        argv, parent = ["sim", str(w["scn"]), "-q"], cwd / "runs"
    else:
        src = cwd / "bench"
        shutil.copytree(w["runlog"].parent, src)
        argv, parent = ["replay", str(src / w["runlog"].name), "-q"], src

    def runs() -> list[str]:
        return sorted(p.name for p in parent.iterdir() if p.is_dir() and not p.name.startswith("."))

    first = runner.invoke(app, argv)
    assert first.exit_code == 0, first.output
    made = runs()
    second = runner.invoke(app, argv)
    assert second.exit_code == 0, second.output
    new = [n for n in runs() if n not in made]
    assert len(new) == 1 and new[0].endswith("-2"), (made, runs())
    assert "tracking_error_m" in json.loads((parent / new[0] / "metrics.json").read_text())
    forced = runner.invoke(app, [*argv, "--force"])
    assert forced.exit_code == 0, forced.output
    assert runs() == sorted([*made, *new])
