"""The bench beside the usual tools on real vcan0 (issue: toolbox).

* ``hilbench replay`` of the log that ``candump -L`` captured gives the run's metrics;
* ``cantools monitor`` with our DBC shows the live bus with our message names;
* ``canplayer`` replays the plant's frames of a run into a lone ``hilbench node vcu``, which
  answers with the run's commands (the open-loop check of docs/can-utils.md).
"""

from __future__ import annotations

import json
import os
import pty
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import can
import pytest

from hilbench.bus.codec import DEFAULT_DBC, Codec
from tests.vcan_run import ReadmeRun as Recorded
from tests.vcan_run import install_env

#: Metrics that describe the run itself (bus, timing), not what the frames say.
#: (solver_*: the run's own timing, which the CLI run records and a replay cannot know)
RUN_ONLY = {
    "bus",
    "complete",
    "faults",
    "relaxations",
    "deadline_misses",
    "solver_calls",
    "solver_ms",
}
#: Messages the SBW/plant node sends (the DBC's transmitter SBW).
PLANT_FRAMES = {m.frame_id for m in Codec().database.messages if m.senders == ["SBW"]}


def test_replay_of_the_candump_log_reproduces_the_run(paper_run: Recorded, tmp_path: Path) -> None:
    run_dir = paper_run.result.out_dir
    # a process of its own, with the run's environment: the kernels the run had (metrics.json
    # names them; this process has whatever HILBENCH_KERNELS the caller's environment holds)
    res = subprocess.run(
        [
            *(sys.executable, "-m", "hilbench", "replay", str(paper_run.candump_log)),
            *("--scenario", str(run_dir / "scenario.yaml"), "--out", str(tmp_path), "--quiet"),
        ],
        env=install_env(),
        capture_output=True,
        text=True,
        check=False,
    )
    assert res.returncode == 0, res.stdout + res.stderr
    ran = json.loads((run_dir / "metrics.json").read_text())
    replayed = json.loads((tmp_path / "metrics.json").read_text())
    keys = (set(ran) | set(replayed)) - RUN_ONLY
    assert {k for k in keys if ran.get(k) != replayed.get(k)} == set()
    assert ran["samples"] > 300
    assert (tmp_path / "trace.csv").read_bytes() == (run_dir / "trace.csv").read_bytes()


def _read_pty(fd: int, until: float, buf: bytearray, want: tuple[bytes, ...]) -> None:
    while time.monotonic() < until and not all(w in buf for w in want):
        ready, _, _ = select.select([fd], [], [], 0.2)
        if ready:
            try:
                buf += os.read(fd, 65536)
            except OSError:
                return


@pytest.mark.timeout(900)
def test_cantools_monitor_shows_our_names(paper_run: Recorded) -> None:
    names = (b"VEH_Stamp", b"SBW_Status", b"VCU_TargetAngle", b"CLK_Tick")
    cmd = [sys.executable, "-m", "cantools", "monitor", "--fd", "--single-line"]
    cmd += ["-i", "socketcan", "-c", "vcan0"]  # one line per message: all 26 fit the screen
    master, slave = pty.openpty()
    env = {**os.environ, "TERM": "xterm", "LINES": "80", "COLUMNS": "200"}
    mon = subprocess.Popen(
        [*cmd, str(DEFAULT_DBC)], stdin=slave, stdout=slave, stderr=slave, env=env
    )
    os.close(slave)
    buf = bytearray()
    try:
        _read_pty(master, time.monotonic() + 240.0, buf, (b"Received",))  # its UI is up
        player = subprocess.Popen(
            ["canplayer", "-I", str(paper_run.result.out_dir / "bus.log"), "-l", "i"]
        )
        try:
            _read_pty(master, time.monotonic() + 240.0, buf, names)
        finally:
            player.send_signal(signal.SIGINT)
            player.wait(10)
        os.write(master, b"q")
        mon.wait(60)
    finally:
        if mon.poll() is None:
            mon.kill()
            mon.wait()
        os.close(master)
    missing = [n.decode() for n in names if n not in buf]
    assert missing == [], f"cantools monitor did not show {missing}: {bytes(buf[-2000:])!r}"


def _plant_part(log: Path, out: Path, periods: int, stretch: float) -> int:
    """The plant's frames of the first ``periods`` periods of ``log``, timestamps stretched."""
    lines = []
    t0: float | None = None
    ticks = 0
    for line in log.read_text().splitlines():
        stamp, iface, frame = line.split(" ", 2)
        ident = int(frame.split("#", 1)[0], 16)
        if ident not in PLANT_FRAMES:
            continue
        t = float(stamp.strip("()"))
        t0 = t if t0 is None else t0
        if ident == 0x60:  # CLK_Tick
            ticks += 1
            if ticks > periods:
                break
        lines.append(f"({t0 + (t - t0) * stretch:.6f}) {iface} {frame}")
    out.write_text("\n".join(lines) + "\n")
    return len(lines)


@pytest.mark.timeout(900)
def test_canplayer_drives_a_lone_vcu_open_loop(paper_run: Recorded, tmp_path: Path) -> None:
    """The VCU fed the plant's recorded frames sends the recorded commands, bit for bit."""
    run_dir = paper_run.result.out_dir
    periods = 40
    part = tmp_path / "plant.log"
    _plant_part(run_dir / "bus.log", part, periods, stretch=25.0)  # the VM is slow
    recorded = [
        bytes(m.data)
        for m in can.CanutilsLogReader(str(run_dir / "bus.log"))
        if m.arbitration_id == 0xA0
    ][: periods - 1]
    (tmp_path / "vcu").mkdir()
    vcu = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "hilbench.nodes.process",
            "vcu",
            str(run_dir / "scenario.yaml"),
            "--interface",
            "socketcan",
            "--channel",
            "vcan0",
            "--out",
            str(tmp_path / "vcu"),
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    got: list[bytes] = []
    try:
        assert vcu.stdout is not None
        assert vcu.stdout.readline().startswith("READY")
        with can.Bus(interface="socketcan", channel="vcan0", fd=True) as bus:
            bus.set_filters([{"can_id": 0xA0, "can_mask": 0x7FF, "extended": False}])
            subprocess.run(["canplayer", "-I", str(part)], check=True, timeout=600)
            end = time.monotonic() + 60.0
            while len(got) < len(recorded) and time.monotonic() < end:
                m = bus.recv(0.5)
                if m is not None:
                    got.append(bytes(m.data))
    finally:
        vcu.terminate()
        vcu.wait(30)
    if len(got) < len(recorded) // 2:
        pytest.fail(f"the lone VCU answered {len(got)} of {len(recorded)} periods")
    assert got == recorded[: len(got)]
