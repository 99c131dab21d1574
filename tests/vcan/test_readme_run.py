"""The README's vcan0 command, run as written: ``.venv/bin/hilbench run
scenarios/paper-dlc-120.yaml -i socketcan -c vcan0`` (three node processes, default
readiness settings; it gave up after 30 s in a VM without KVM before readiness waited
for progress).  The run itself is tests/vcan_run.py's, shared with the witness tests."""

from __future__ import annotations

from tests.vcan_run import RUN_DIR, ReadmeRun, readme_command


def test_readme_vcan0_run_passes_unmodified(paper_run: ReadmeRun) -> None:
    assert readme_command() == [
        ".venv/bin/hilbench",
        "run",
        "scenarios/paper-dlc-120.yaml",
        "-i",
        "socketcan",
        "-c",
        "vcan0",
    ]
    proc = paper_run.proc
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "run directory" in proc.stdout
    run_dir = paper_run.result.out_dir
    assert run_dir.parts[-2:] == RUN_DIR.parts
    assert int(paper_run.result.metrics["samples"]) > 100  # type: ignore[call-overload]
    assert (run_dir / "bus.log").stat().st_size > 100_000
    # the three nodes and the recorder ran as processes on vcan0
    assert set(paper_run.result.node_stats) == {"gateway", "plant", "recorder", "vcu"}
