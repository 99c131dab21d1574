"""Host-side tests of the VM runner ``scripts/vm/run.py``.

The boot tests share one VM boot (module-scoped fixture, ~1-2 min under TCG). When the VM cannot
start they skip with the runner's reason, except under CI (``CI=true``), where they fail: CI is
expected to have run ``scripts/vm/setup.sh``. The other tests do not boot anything.
"""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

import pytest

from tests.helpers import ROOT

RUNNER = ROOT / "scripts" / "vm" / "run.py"
EXIT_CODE = 7  # the guest command's chosen exit status

# Inside the VM: list vcan links and all network devices, a python-can round trip on vcan1, a
# file into the repo, a stderr marker, then exit 7. asammdf is hidden only to save ~20 s of
# imports under TCG (python-can imports it eagerly for MF4 logs when it is installed).
GUEST_SCRIPT = """
set -e
ip -br link show type vcan
echo netdevs $(ls /sys/class/net)
.venv/bin/python - <<'PY'
import sys
sys.modules["asammdf"] = None
import can
with can.Bus(interface="socketcan", channel="vcan1") as tx, \\
        can.Bus(interface="socketcan", channel="vcan1") as rx:
    tx.send(can.Message(arbitration_id=0x123, data=b"\\xde\\xad\\xbe\\xef", is_extended_id=False))
    m = rx.recv(timeout=10.0)
    print("pycan", "none" if m is None else f"{m.arbitration_id:03X}#{bytes(m.data).hex()}")
PY
mkdir -p "$OUT_DIR"
echo "$TOKEN" > "$OUT_DIR/result.txt"
echo guest-stderr-marker >&2
exit "$EXIT_CODE"
"""


def _load_runner() -> ModuleType:
    spec = importlib.util.spec_from_file_location("hilbench_vm_run", RUNNER)
    if spec is None or spec.loader is None:
        raise ImportError(RUNNER)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


vmrun = _load_runner()
pytestmark = pytest.mark.timeout(900)  # one boot under TCG on a loaded 2-core host


def _unavailable(reason: str) -> None:
    if os.environ.get("CI") == "true":
        pytest.fail(f"VM tier unavailable under CI: {reason}")
    pytest.skip(f"VM tier unavailable: {reason}")


@dataclass(frozen=True)
class BootResult:
    returncode: int
    stdout: str
    stderr: str
    out_file: Path
    token: str


@pytest.fixture(scope="module")
def boot() -> Iterator[BootResult]:
    check = subprocess.run(
        [sys.executable, str(RUNNER), "--check"], capture_output=True, text=True, check=False
    )
    if check.returncode != 0:
        _unavailable(check.stderr.strip())
    runs = ROOT / "runs"
    runs_existed = runs.exists()
    out_dir = runs / f".vm-test-{os.getpid()}"
    token = f"from-the-vm-{os.getpid()}"
    env = [f"OUT_DIR={out_dir}", f"TOKEN={token}", f"EXIT_CODE={EXIT_CODE}"]
    command = ["env", *env, "bash", "-c", GUEST_SCRIPT]
    try:
        argv = [sys.executable, str(RUNNER), "--vcan", "vcan0,vcan1", "--timeout", "600"]
        proc = subprocess.run(
            [*argv, "--", *command],
            capture_output=True,
            text=True,
            check=False,
            timeout=700,
        )
        if proc.returncode == vmrun.EXIT_VM_UNAVAILABLE and "vm: error:" in proc.stderr:
            _unavailable(proc.stderr.strip())
        yield BootResult(proc.returncode, proc.stdout, proc.stderr, out_dir / "result.txt", token)
    finally:
        shutil.rmtree(out_dir, ignore_errors=True)
        if not runs_existed and runs.exists() and not any(runs.iterdir()):
            runs.rmdir()


@pytest.mark.slow  # shares one VM boot (1-2 min under TCG)
def test_exit_code_of_the_guest_command_comes_back(boot: BootResult) -> None:
    assert boot.returncode == EXIT_CODE, boot.stderr


@pytest.mark.slow  # shares one VM boot (1-2 min under TCG)
def test_vcan_interfaces_exist_and_are_up(boot: BootResult) -> None:
    links = {line.split()[0]: line for line in boot.stdout.splitlines() if line.startswith("vcan")}
    assert set(links) == {"vcan0", "vcan1"}, boot.stdout
    assert all("UP" in line for line in links.values())


@pytest.mark.slow  # shares one VM boot (1-2 min under TCG)
def test_guest_has_no_network_device_but_lo_and_vcan(boot: BootResult) -> None:
    netdevs = [line.split()[1:] for line in boot.stdout.splitlines() if line.startswith("netdevs")]
    assert netdevs, boot.stdout
    assert sorted(netdevs[0]) == ["lo", "vcan0", "vcan1"]


@pytest.mark.slow  # shares one VM boot (1-2 min under TCG)
def test_python_can_round_trip_on_vcan_in_the_guest(boot: BootResult) -> None:
    assert "pycan 123#deadbeef" in boot.stdout.splitlines(), boot.stdout + boot.stderr


@pytest.mark.slow  # shares one VM boot (1-2 min under TCG)
def test_file_written_in_the_guest_appears_in_the_repo(boot: BootResult) -> None:
    assert boot.out_file.read_text(encoding="utf-8").strip() == boot.token


@pytest.mark.slow  # shares one VM boot (1-2 min under TCG)
def test_guest_stderr_streams_separately_with_a_timing_summary(boot: BootResult) -> None:
    assert "guest-stderr-marker" in boot.stderr
    assert "guest-stderr-marker" not in boot.stdout
    assert "boot-to-command" in boot.stderr


def test_find_kernel_picks_the_newest_version(tmp_path: Path) -> None:
    for name in ("vmlinuz-6.1.0-9-amd64", "vmlinuz-6.1.0-58-amd64", "vmlinuz-5.10.0-30-amd64"):
        (tmp_path / name).write_bytes(b"")
    newest: Path = vmrun.find_kernel(tmp_path)
    assert newest.name == "vmlinuz-6.1.0-58-amd64"


def test_find_kernel_without_a_kernel_names_the_setup_script(tmp_path: Path) -> None:
    with pytest.raises(vmrun.VMUnavailableError, match=r"linux-image-amd64.*setup\.sh"):
        vmrun.find_kernel(tmp_path)


def test_guest_script_makes_each_vcan_and_quotes_the_command(tmp_path: Path) -> None:
    config = vmrun.VMConfig(command=("echo", "a b; c"), vcan=("vcan0", "vcan1"))
    script: str = vmrun.build_guest_script(config, tmp_path, (Path("/opt/py"),))
    assert "modprobe vcan" in script
    assert "ip link add dev vcan1 type vcan && ip link set up vcan1" in script
    lines = script.splitlines()
    assert "cached /opt/py" in lines
    assert lines.index("cached /opt/py") < lines.index("echo 'a b; c'")
    assert script.index("modprobe vcan") < script.index("echo 'a b; c'")


def test_missing_kernel_exits_3_with_the_setup_command() -> None:
    proc = subprocess.run(
        [sys.executable, str(RUNNER), "--check", "--kernel", "/nonexistent/vmlinuz-0"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 3
    assert "/nonexistent/vmlinuz-0" in proc.stderr
    assert "scripts/vm/setup.sh" in proc.stderr


def test_bad_interface_name_is_refused_before_booting() -> None:
    proc = subprocess.run(
        [sys.executable, str(RUNNER), "--check", "--vcan", "vcan0,bad name!"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 3
    assert "invalid vcan interface name" in proc.stderr


def test_command_is_required() -> None:
    proc = subprocess.run(
        [sys.executable, str(RUNNER), "--timeout", "5"], capture_output=True, text=True, check=False
    )
    assert proc.returncode == 2
    assert "COMMAND" in proc.stderr
