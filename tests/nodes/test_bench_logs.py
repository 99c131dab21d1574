"""bus.log is readable by others, and the latch rule can be counted from it."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import can
import cantools
import pytest
from cantools.database.can import Database

from hilbench.bus.codec import DEFAULT_DBC
from hilbench.nodes import run_bench
from hilbench.scenario import load_scenario
from tests.helpers import PAPER

from .conftest import bench_run, sim_run


@pytest.mark.slow
def test_latch_rule_is_visible_in_the_log(bench_dir: Path) -> None:
    """Count commands overwritten before any SBW cycle start from the raw log, independently
    of hilbench's decoder: every SBW_Arrival is a command that reached the mailbox; every
    SBW_Status with Fresh=1 is one that was applied.  The rest were overwritten."""
    b = bench_run(bench_dir, "virtual", 1)
    db = cantools.database.load_file(str(DEFAULT_DBC))
    assert isinstance(db, Database)
    arrivals = fresh = overwritten_field = 0

    def field(msg: can.Message, signal: str) -> int:
        values = db.decode_message(msg.arbitration_id, bytes(msg.data), decode_choices=False)
        assert isinstance(values, dict)
        value = values[signal]
        assert isinstance(value, int | float)
        return int(value)

    for msg in can.CanutilsLogReader(str(b.out_dir / "bus.log")):
        name = db.get_message_by_frame_id(msg.arbitration_id).name
        if name == "SBW_Arrival":
            arrivals += 1
        elif name == "SBW_Status":
            fresh += field(msg, "Fresh")
        elif name == "SBW_StatusMailbox":
            overwritten_field += field(msg, "Overwritten")
    model = sim_run(bench_dir, 1, quantised=False).metrics["overwritten_commands"]
    assert arrivals - fresh == model
    assert overwritten_field == model
    assert model > 0  # peak 3 Ts: the mailbox does overwrite (Fig. 2)


def test_python_can_reads_every_line(bench_dir: Path) -> None:
    b = bench_run(bench_dir, "virtual", 1)
    lines = (b.out_dir / "bus.log").read_text().splitlines()
    frames = list(can.CanutilsLogReader(str(b.out_dir / "bus.log")))
    assert len(frames) == len(lines) == b.metrics["bus"]["frames"]  # type: ignore[index]


@pytest.mark.slow
def test_cantools_decode_decodes_every_frame(bench_dir: Path) -> None:
    b = bench_run(bench_dir, "virtual", 1)
    log = (b.out_dir / "bus.log").read_text()
    out = subprocess.run(
        [sys.executable, "-m", "cantools", "decode", str(DEFAULT_DBC)],
        input=log,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    n = len(log.splitlines())
    assert out.count("::") == n  # one decoded message per line
    assert "Unknown frame id" not in out


def test_a_failing_log_fails_a_virtual_run_and_names_the_recorder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The virtual run's recorder logs in the senders' threads: a write that fails (a full
    disk) must stop neither the plant nor the run silently: the run fails naming it."""
    from hilbench.bus.log import CandumpLogWriter
    from hilbench.errors import NodeError

    calls = {"n": 0}
    original = CandumpLogWriter.on_message_received

    def flaky(self: CandumpLogWriter, msg: can.Message) -> None:
        calls["n"] += 1
        if calls["n"] > 50:
            raise OSError(28, "No space left on device")
        original(self, msg)

    monkeypatch.setattr(CandumpLogWriter, "on_message_received", flaky)
    scn = load_scenario(PAPER, overrides={"duration_s": 0.5})
    with pytest.raises(NodeError, match=r"recorder failed: .*No space left"):
        run_bench(scn, out_dir=tmp_path / "run", base_dir=PAPER.parent, interface="virtual")
    assert calls["n"] > 50
