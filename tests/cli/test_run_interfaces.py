"""``hilbench run -i NAME`` for any python-can interface, ``--bus-kwargs`` and ``--external``:
every refusal is one line on stderr, exit 2, no traceback and no run directory."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from hilbench.cli.app import app
from tests.helpers import ROOT

SCN = str(ROOT / "scenarios" / "motorway-exit.yaml")
RT = ["--set", "clock.mode=realtime"]
runner = CliRunner()


@pytest.mark.parametrize(
    ("args", "phrase"),
    [
        # drivers absent here: PCAN-Basic (OSError), Kvaser canlib (NameError inside python-can)
        (
            [*RT, "-i", "pcan", "-c", "PCAN_USBBUS1"],
            "cannot open interface pcan, channel "
            "PCAN_USBBUS1: its driver or library is not installed here (pcanbasic library not "
            "found.",
        ),
        (
            [*RT, "-i", "kvaser", "-c", "0"],
            "cannot open interface kvaser, channel 0: its driver or library is not installed here",
        ),
        (
            [*RT, "-i", "gs_usb", "-c", "0", "--bus-kwargs", "bitrate=500000"],
            "cannot open interface gs_usb, channel 0: its driver or library is not installed here",
        ),
        (
            ["-i", "pcan"],
            "clock.mode lockstep: interface pcan is a real bus, and a real ECU "
            "cannot follow lockstep ticks; run it in realtime (--set clock.mode=realtime)",
        ),
        (
            ["-i", "nosuch"],
            "interface 'nosuch': expected auto, virtual, socketcan, udp-netns "
            "or a python-can interface (",
        ),
        (
            [*RT, "-i", "udp_multicast"],
            "interface udp_multicast: refused, its packets could leave the machine; use udp-netns",
        ),
        (
            ["-i", "virtual", "--bus-kwargs", "bitrate=1"],
            "--bus-kwargs: only for a python-can hardware interface",
        ),
        (["-i", "pcan", "--bus-kwargs", "=1"], "--bus-kwargs: expected KEY=VALUE"),
        (["-i", "pcan", "--bus-kwargs", "{1"], "--bus-kwargs: expected a JSON object"),
        (
            ["-i", "virtual", "--external", "vcu"],
            "--external vcu: the virtual bus is in-process and no other process can join it",
        ),
        (
            ["-i", "virtual", "--external", "gateway"],
            "bus.external[0]: expected input should be 'vcu', got 'gateway'",
        ),
    ],
)
def test_refused_with_one_line_and_exit_2(args: list[str], phrase: str, tmp_path: Path) -> None:
    out = tmp_path / "run"
    res = runner.invoke(app, ["run", SCN, "-o", str(out), "-q", *args])
    assert res.exit_code == 2, (res.exit_code, res.stderr, res.stdout)
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, res.stderr
    assert phrase in " ".join(lines[0].split()), lines[0]
    assert "Traceback" not in res.stderr + res.stdout
    assert not out.exists()


def test_run_help_says_a_real_ecu_cannot_follow_lockstep() -> None:
    res = runner.invoke(app, ["run", "--help"], env={"COLUMNS": "200"})
    text = " ".join(res.stdout.split())
    assert "a real ECU cannot follow lockstep ticks" in text
    assert "--bus-kwargs" in text and "pcan, kvaser, vector, slcan, gs_usb" in text
