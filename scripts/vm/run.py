#!/usr/bin/env python3
"""Run a command inside a throw-away VM whose kernel has vcan: the real-SocketCAN tier.

The host kernel may lack CAN support entirely, so the vcan tier boots Debian's
``linux-image-amd64`` kernel with virtme-ng (``vng``) under QEMU software emulation (TCG,
``--disable-kvm``). The guest sees the host's own root file system read-only over 9p, the
repository read-write (results come back), and gets fresh ``vcan`` interfaces before the command
runs with cwd = the repository root::

    python3 scripts/vm/run.py -- .venv/bin/python -m pytest -m vcan
    python3 scripts/vm/run.py --vcan vcan0,vcan1 --timeout 600 -- candump -L vcan0

The command's stdout/stderr stream through; the exit status is the command's. Exit 3 means the
VM could not be used (no kernel, no qemu, no vng, boot timeout); 124 means the command hit
``--timeout``. Details, measured times and design choices: ``docs/vcan-vm.md``.

This script is stdlib-only so that it runs with the system ``python3`` as well as with the project
venv; for the same reason it does not import ``hilbench.errors`` and raises its own
:class:`VMUnavailableError`.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import IO

__all__ = [
    "EXIT_TIMEOUT",
    "EXIT_VM_UNAVAILABLE",
    "VMConfig",
    "VMResult",
    "VMUnavailableError",
    "build_guest_script",
    "default_cached_dirs",
    "find_kernel",
    "main",
    "preflight",
    "run_in_vm",
]

REPO = Path(__file__).resolve().parents[2]
SETUP_HINT = f"bash {REPO / 'scripts' / 'vm' / 'setup.sh'}"
EXIT_VM_UNAVAILABLE = 3
EXIT_TIMEOUT = 124
_POLL_S = 0.1
# Read-only, metadata-cached re-mount of the Python trees (see docs/vcan-vm.md, "9p caching").
_CACHED_MOUNT_OPTS = "ro,trans=virtio,version=9p2000.L,access=any,msize=524288,cache=loose"
_IFACE_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_-]{0,14}$")


class VMUnavailableError(RuntimeError):
    """The VM cannot be started or set up; the message names what is missing and the fix."""


class _TerminatedError(Exception):
    """SIGTERM/SIGHUP arrived: unwind so that the VM is stopped and the state dir removed."""


def _on_signal(signum: int, frame: FrameType | None) -> None:
    raise _TerminatedError(signum)


@dataclass(frozen=True)
class VMConfig:
    """What to run in the VM and how.

    ``timeout_s`` bounds the whole run (boot + command, wall seconds); ``boot_timeout_s``
    bounds the time until the guest script starts. ``cached_ro_dirs`` are host directories
    (default: the project venv and its base interpreter) shown read-only with 9p metadata
    caching, which makes Python imports several times faster under TCG.
    """

    command: tuple[str, ...]
    timeout_s: float = 1800.0
    boot_timeout_s: float = 300.0
    memory: str = "1G"
    cpus: int | None = None
    vcan: tuple[str, ...] = ("vcan0",)
    rwdirs: tuple[Path, ...] = ()
    cached_ro_dirs: tuple[Path, ...] | None = None
    kernel: Path | None = None
    repo: Path = REPO
    vng: Path | None = None


@dataclass
class VMResult:
    """Outcome of one VM run; times are host wall-clock seconds."""

    returncode: int
    boot_s: float | None = None
    guest_uptime_at_start_s: float | None = None
    total_s: float = 0.0
    kernel: str = ""
    messages: list[str] = field(default_factory=list)


def _version_key(path: Path) -> list[tuple[int, str]]:
    """Sort key for ``vmlinuz-6.1.0-58-amd64``: numeric runs compare as numbers."""
    parts = re.split(r"(\d+)", path.name)
    return [(int(p), "") if p.isdigit() else (-1, p) for p in parts if p]


def find_kernel(boot: Path = Path("/boot")) -> Path:
    """The newest ``boot/vmlinuz-*`` by version; raises :class:`VMUnavailableError`."""
    kernels = sorted(boot.glob("vmlinuz-*"), key=_version_key)
    if not kernels:
        raise VMUnavailableError(
            f"no kernel image {boot}/vmlinuz-* (apt package linux-image-amd64): run {SETUP_HINT}"
        )
    return kernels[-1]


def _find_vng(config: VMConfig) -> Path | None:
    if config.vng is not None:
        return config.vng
    local = config.repo / ".venv-vm" / "bin" / "vng"
    if local.exists():
        return local
    found = shutil.which("vng")
    return Path(found) if found else None


def default_cached_dirs(repo: Path) -> tuple[Path, ...]:
    """The project venv and the interpreter prefix it points to (``home`` in pyvenv.cfg).

    A ``.venv`` that is a symlink (a git worktree sharing another checkout's venv) is named by
    its target: that is where the guest's 9p mount of it is."""
    venv = (repo / ".venv").resolve()
    cfg = venv / "pyvenv.cfg"
    if not cfg.exists():
        return ()
    dirs = [venv]
    for line in cfg.read_text(encoding="utf-8").splitlines():
        key, _, value = line.partition("=")
        if key.strip() == "home" and value.strip():
            prefix = Path(value.strip()).resolve().parent
            if prefix != Path("/usr") and prefix != Path("/") and prefix.is_dir():
                dirs.append(prefix)
    return tuple(dirs)


def preflight(config: VMConfig) -> tuple[Path, Path]:
    """Check that a VM can start; return ``(kernel, vng)`` or raise :class:`VMUnavailableError`."""
    missing: list[str] = []
    kernel: Path | None = config.kernel
    if kernel is None:
        try:
            kernel = find_kernel()
        except VMUnavailableError as exc:
            missing.append(str(exc))
    if kernel is not None:
        if not os.access(kernel, os.R_OK):
            missing.append(f"kernel image {kernel} is missing or not readable (run as root?)")
        else:
            modules = Path("/lib/modules") / kernel.name.removeprefix("vmlinuz-")
            if not any(modules.glob("kernel/drivers/net/can/vcan.ko*")):
                missing.append(f"kernel {kernel.name} has no vcan module under {modules}")
    if shutil.which("qemu-system-x86_64") is None:
        missing.append("qemu-system-x86_64 not on PATH (apt package qemu-system-x86)")
    vng = _find_vng(config)
    if vng is None or not os.access(vng, os.X_OK):
        missing.append(f"vng (virtme-ng) not found in {config.repo / '.venv-vm'} nor on PATH")
    for iface in config.vcan:
        if not _IFACE_RE.match(iface):
            missing.append(f"invalid vcan interface name {iface!r}")
    if missing or kernel is None or vng is None:
        raise VMUnavailableError(
            "cannot start the vcan VM:\n  - " + "\n  - ".join(missing) + f"\nset up: {SETUP_HINT}"
        )
    return kernel, vng


def build_guest_script(config: VMConfig, state: Path, cached: tuple[Path, ...]) -> str:
    """The bash script the guest runs: re-mount caches, make vcan, run, record the status.

    Status files in ``state`` (a read-write share): ``started`` (guest uptime, s),
    ``setup_failed`` (reason) and ``rc`` (exit status). The command's status is also the
    script's, which virtme-ng passes on as its own.
    """
    q = shlex.quote
    lines = [
        "#!/bin/bash",
        "# generated by scripts/vm/run.py",
        "set -u",
        f"state={q(str(state))}",
        "cut -d' ' -f1 /proc/uptime > \"$state/started\"",
        'fail() { echo "vm-guest: $*" >&2; echo "$*" > "$state/setup_failed"; sync; exit 3; }',
        "cached() {",
        '    local tag; tag=$(awk -v d="$1" \'$2 == d && $3 == "9p" {t = $1} END {print t}\''
        " /proc/mounts)",
        '    [ -n "$tag" ] || fail "no 9p mount at $1"',
        '    umount "$1" || fail "cannot unmount $1"',
        f'    mount -t 9p -o {_CACHED_MOUNT_OPTS} "$tag" "$1" || fail "cannot mount $tag at $1"',
        "}",
        "cd /",
        *(f"cached {q(str(d))}" for d in cached),
    ]
    if config.vcan:
        lines.append('modprobe vcan || fail "modprobe vcan failed in kernel $(uname -r)"')
    for iface in config.vcan:
        lines.append(
            f"ip link add dev {q(iface)} type vcan && ip link set up {q(iface)}"
            f' || fail "cannot create {iface}"'
        )
    lines += [
        f'cd {q(str(config.repo))} || fail "no {config.repo} in the guest"',
        # the guest's emulated CPU is not the host's: numba's kernels compiled (and cached, in
        # the shared tree) for a generic CPU serve both (docs/vcan-vm.md, "Compiled kernels")
        'export NUMBA_CPU_NAME="${NUMBA_CPU_NAME:-generic}"',
        shlex.join(config.command),
        "rc=$?",
        "sync",
        'echo "$rc" > "$state/rc"',
        "sync",
        'exit "$rc"',
    ]
    return "\n".join(lines) + "\n"


def _vng_argv(
    config: VMConfig, kernel: Path, vng: Path, state: Path, cached: tuple[Path, ...]
) -> list[str]:
    argv = [str(vng), "--disable-kvm", "--run", str(kernel), "--force-9p"]
    argv += ["--memory", config.memory, "--cwd", "/"]
    if config.cpus is not None:
        argv += ["--cpus", str(config.cpus)]
    for d in (config.repo, *config.rwdirs, state):
        argv += ["--rwdir", str(d)]
    for d in cached:
        argv += ["--rodir", str(d)]
    argv += ["--exec", f"bash {shlex.quote(str(state / 'guest.sh'))}"]
    return argv


def _read(path: Path) -> str | None:
    try:
        return path.read_text(encoding="utf-8").strip()
    except OSError:
        return None


def _pump(source: IO[bytes] | None, sink: IO[bytes]) -> threading.Thread:
    """Copy a pipe to ``sink`` as data arrives (a thread).

    vng's QEMU re-opens ``/proc/self/fd/1`` and ``/proc/self/fd/2``: on a regular file that
    means a second, truncating writer at offset 0, which garbles the output. Pipes are safe, so
    the runner always hands vng pipes and forwards their contents itself.
    """

    def copy() -> None:
        if source is None:
            return
        fd = source.fileno()
        while chunk := os.read(fd, 65536):
            sink.write(chunk)
            sink.flush()
        source.close()

    thread = threading.Thread(target=copy, daemon=True)
    thread.start()
    return thread


def _stop(proc: subprocess.Popen[bytes]) -> None:
    """Terminate vng and its qemu child (their own process group) and wait until all are gone."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            break
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline:
            proc.poll()  # reap vng so that only live members keep the group alive
            try:
                os.killpg(proc.pid, 0)
            except ProcessLookupError:
                break
            time.sleep(0.05)
        else:
            continue
        break
    proc.wait()


def run_in_vm(
    config: VMConfig, *, stdout: IO[bytes] | None = None, stderr: IO[bytes] | None = None
) -> VMResult:
    """Boot the VM, run ``config.command`` in it, return its status and timings.

    Output goes to ``stdout``/``stderr`` (default: this process's). Raises
    :class:`VMUnavailableError` if the VM cannot start or the guest setup fails.
    """
    kernel, vng = preflight(config)
    cached = (
        default_cached_dirs(config.repo) if config.cached_ro_dirs is None else config.cached_ro_dirs
    )
    env = dict(os.environ)
    env["PATH"] = f"{vng.parent}{os.pathsep}{env.get('PATH', '')}"  # vng runs virtme-run from PATH
    result = VMResult(returncode=EXIT_VM_UNAVAILABLE, kernel=kernel.name)
    t0 = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="hilbench-vm-", dir="/tmp") as tmp:
        state = Path(tmp)
        (state / "guest.sh").write_text(build_guest_script(config, state, cached), encoding="utf-8")
        proc = subprocess.Popen(
            _vng_argv(config, kernel, vng, state, cached),
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            env=env,
            start_new_session=True,
        )
        pumps = [
            _pump(proc.stdout, stdout if stdout is not None else sys.stdout.buffer),
            _pump(proc.stderr, stderr if stderr is not None else sys.stderr.buffer),
        ]
        try:
            timed_out = _wait(proc, config, state, result, t0)
        finally:
            _stop(proc)
            for pump in pumps:
                pump.join(timeout=5.0)
        result.total_s = time.monotonic() - t0
        uptime = _read(state / "started")
        result.guest_uptime_at_start_s = float(uptime) if uptime else None
        failed = _read(state / "setup_failed")
        rc_text = _read(state / "rc")
    if result.boot_s is None:
        limit = min(config.boot_timeout_s, config.timeout_s)
        why = f"no boot within {limit:g} s" if timed_out else "vng exited"
        raise VMUnavailableError(
            f"the VM did not start ({why}, vng status {proc.returncode}); "
            f"kernel {kernel}; check with: {SETUP_HINT}"
        )
    if failed is not None:
        raise VMUnavailableError(f"guest setup failed: {failed}")
    if rc_text is not None and rc_text.lstrip("-").isdigit():
        result.returncode = int(rc_text)
    elif timed_out:
        result.returncode = EXIT_TIMEOUT
        result.messages.append(f"command timed out after {config.timeout_s:g} s (total)")
    else:
        result.returncode = proc.returncode if proc.returncode not in (None, 0) else 1
        result.messages.append("the VM stopped before the command finished")
    return result


def _wait(
    proc: subprocess.Popen[bytes], config: VMConfig, state: Path, result: VMResult, t0: float
) -> bool:
    """Wait for vng to exit; record the boot time; return True on a boot or total timeout."""
    started = state / "started"
    while True:
        with contextlib.suppress(subprocess.TimeoutExpired):
            proc.wait(timeout=_POLL_S)
        now = time.monotonic() - t0
        if result.boot_s is None and started.exists():
            result.boot_s = now
        if proc.returncode is not None:
            return False
        if result.boot_s is None and now > config.boot_timeout_s:
            return True
        if now > config.timeout_s:
            return True


def _parse(argv: list[str]) -> tuple[argparse.Namespace, list[str]]:
    if "--" in argv:
        i = argv.index("--")
        own, command = argv[:i], argv[i + 1 :]
    else:
        own, command = argv, []
    p = argparse.ArgumentParser(
        prog="scripts/vm/run.py",
        description="Run COMMAND in a VM with vcan interfaces (cwd = repo root). "
        f"Exit status: COMMAND's; {EXIT_VM_UNAVAILABLE} = VM unavailable; "
        f"{EXIT_TIMEOUT} = timeout.",
        usage="%(prog)s [options] -- COMMAND...",
    )
    p.add_argument("--timeout", type=float, default=1800.0, help="total wall seconds (1800)")
    p.add_argument("--boot-timeout", type=float, default=300.0, help="seconds to boot (300)")
    p.add_argument("--memory", default="1G", help="guest memory (1G)")
    p.add_argument("--cpus", type=int, default=None, help="guest CPUs (default: all host CPUs)")
    p.add_argument("--vcan", default="vcan0", help="comma-separated vcan interfaces ('' = none)")
    p.add_argument("--rwdir", action="append", type=Path, default=[], help="extra rw directory")
    p.add_argument(
        "--kernel", type=Path, default=None, help="kernel image (newest /boot/vmlinuz-*)"
    )
    p.add_argument("--no-cache", action="store_true", help="no cached read-only venv mounts")
    p.add_argument("--check", action="store_true", help="only check that a VM can start")
    p.add_argument("-q", "--quiet", action="store_true", help="no timing summary on stderr")
    args = p.parse_args(own)
    if not command and not args.check:
        p.error("missing COMMAND after --")
    return args, command


def main(argv: list[str] | None = None) -> int:
    """CLI entry point; returns the exit status."""
    args, command = _parse(sys.argv[1:] if argv is None else argv)
    config = VMConfig(
        command=tuple(command),
        timeout_s=args.timeout,
        boot_timeout_s=args.boot_timeout,
        memory=args.memory,
        cpus=args.cpus,
        vcan=tuple(v for v in args.vcan.split(",") if v),
        rwdirs=tuple(d.resolve() for d in args.rwdir),
        cached_ro_dirs=() if args.no_cache else None,
        kernel=args.kernel,
    )
    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, _on_signal)
    try:
        if args.check:
            kernel, vng = preflight(config)
            print(f"vm: ready: kernel {kernel}, vng {vng}", file=sys.stderr)
            return 0
        sys.stdout.flush()
        result = run_in_vm(config)
    except VMUnavailableError as exc:
        print(f"vm: error: {exc}", file=sys.stderr)
        return EXIT_VM_UNAVAILABLE
    except KeyboardInterrupt:
        print("vm: interrupted; the VM was stopped", file=sys.stderr)
        return 130
    except _TerminatedError as exc:
        print(f"vm: terminated by signal {exc.args[0]}; the VM was stopped", file=sys.stderr)
        return 128 + int(exc.args[0])
    for message in result.messages:
        print(f"vm: {message}", file=sys.stderr)
    if not args.quiet:
        boot = f"{result.boot_s:.1f} s" if result.boot_s is not None else "?"
        print(
            f"vm: kernel {result.kernel}, boot-to-command {boot} "
            f"(guest uptime {result.guest_uptime_at_start_s} s), total {result.total_s:.1f} s, "
            f"exit {result.returncode}",
            file=sys.stderr,
        )
    return result.returncode


if __name__ == "__main__":
    sys.exit(main())
