"""Bounds on every input, checked before work starts (docs/faults.md, "Bounds").

Each bound has a default and an environment variable that raises (or lowers) it; a value
beyond it is an :class:`~hilbench.errors.InputError` (exit 2) whose one line names the bound
and how to raise it.  Light at import time (standard library and ``hilbench.errors`` only):
the CLI modules use it.

File readers go through :func:`read_input` / :func:`open_input`: a regular file only (a FIFO,
a device or a socket is refused at once instead of blocking), no larger than its bound, read
once.  :func:`spool_stream` is the one exception: it reads a pipe (``/dev/stdin``, ``<(...)``)
once into a temporary regular file, with the same byte bound, for ``hilbench export``.
"""

from __future__ import annotations

import fcntl
import os
import stat
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

from hilbench.errors import InputError
from hilbench.settings import BOUNDS, settings

__all__ = [
    "DBC_MB",
    "FILE_MB",
    "LOG_MB",
    "PERIODS",
    "RUNS",
    "Bound",
    "open_input",
    "read_input",
    "read_json_input",
    "read_text_input",
    "spool_stream",
]


@dataclass(frozen=True)
class Bound:
    """One bound: its default, and the environment variable that overrides it."""

    what: str
    default: int
    env: str

    @property
    def value(self) -> int:
        """The effective bound (its variable, read by hilbench.settings, or the default)."""
        return settings().bound(self.env)

    def check(self, n: int, where: str, hint: str = "") -> None:
        """InputError when ``n`` exceeds the bound: ``where: N WHAT exceed the bound ...``."""
        limit = self.value
        if n > limit:
            extra = f"; {hint}" if hint else ""
            raise InputError(
                f"{where}: {n:,} {self.what} exceed the bound of {limit:,} "
                f"(set {self.env} to raise it{extra})"
            )


#: Periods of one run: 3600 s at Ts = 1 ms, the longest run the scenario model allows.
PERIODS = Bound("periods", BOUNDS["HILBENCH_MAX_PERIODS"], "HILBENCH_MAX_PERIODS")
#: Runs of one compare / sweep / tune invocation (a sweep's grid points are counted from its
#: axes before any point is built).
RUNS = Bound("runs", BOUNDS["HILBENCH_MAX_RUNS"], "HILBENCH_MAX_RUNS")
#: Size of a small input file (delay trace, checkpoint, metrics.json, tune.json), MiB: a
#: 16 MiB trace is ~3 million delays (17 h of commands at 20 ms) and ~0.4 GB parsed.
FILE_MB = Bound("MiB", BOUNDS["HILBENCH_MAX_FILE_MB"], "HILBENCH_MAX_FILE_MB")
#: Size of a CAN database (DBC/ARXML/KCD) file, MiB: cantools parses it whole, slowly.
DBC_MB = Bound("MiB", BOUNDS["HILBENCH_MAX_DBC_MB"], "HILBENCH_MAX_DBC_MB")
#: Size of a candump log (replay, export, watch), MiB.
LOG_MB = Bound("MiB", BOUNDS["HILBENCH_MAX_LOG_MB"], "HILBENCH_MAX_LOG_MB")

_MiB = 1 << 20


def _stat(path: Path, what: str) -> os.stat_result:
    """``os.stat(path)``; a missing or unreadable path is the InputError naming ``what``."""
    try:
        return os.stat(path)
    except FileNotFoundError:
        raise InputError(f"{path}: expected an existing {what}, got no such file") from None
    except OSError as exc:
        raise InputError(f"{path}: expected a readable {what}, got {exc.strerror}") from None


def _check_stat(path: Path, what: str, bound: Bound) -> os.stat_result:
    st = _stat(path, what)
    if stat.S_ISDIR(st.st_mode):
        raise InputError(f"{path}: expected a {what}, got a directory")
    if not stat.S_ISREG(st.st_mode):
        raise InputError(f"{path}: expected a regular file ({what}), got a pipe, device or socket")
    limit = bound.value
    if st.st_size > limit * _MiB:
        raise InputError(
            f"{path}: {what} of {st.st_size / _MiB:.1f} MiB exceeds the bound of {limit} MiB "
            f"(set {bound.env} to raise it)"
        )
    return st


def open_input(path: Path, what: str, bound: Bound = FILE_MB) -> BinaryIO:
    """Open a regular input file no larger than ``bound`` for reading (binary)."""
    _check_stat(path, what, bound)
    try:
        return path.open("rb")
    except OSError as exc:
        raise InputError(f"{path}: expected a readable {what}, got {exc.strerror}") from None


def read_input(path: Path, what: str, bound: Bound = FILE_MB) -> bytes:
    """The bytes of a regular input file no larger than ``bound`` (read once, capped)."""
    limit = bound.value * _MiB
    with open_input(path, what, bound) as fh:
        try:
            raw = fh.read(limit + 1)
        except OSError as exc:
            raise InputError(f"{path}: expected a readable {what}, got {exc.strerror}") from None
    if len(raw) > limit:
        raise InputError(
            f"{path}: {what} exceeds the bound of {bound.value} MiB (set {bound.env} to raise it)"
        )
    return raw


def read_text_input(path: Path, what: str, bound: Bound = FILE_MB) -> str:
    """:func:`read_input` decoded as UTF-8 (an InputError naming the line otherwise)."""
    raw = read_input(path, what, bound)
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        raise InputError(
            f"{path}: expected UTF-8 text ({what}), got byte 0x{raw[exc.start]:02x} at line {line}"
        ) from None


def read_json_input(path: Path, what: str, bound: Bound = FILE_MB) -> dict[str, object]:
    """A JSON object from a regular, bounded file; a truncated or invalid file, or one that
    holds no object, is an InputError naming the line and column."""
    import json

    text = read_text_input(path, what, bound)
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(
            f"{path}: expected valid JSON ({what}), got {exc.msg} at line {exc.lineno}, "
            f"column {exc.colno}"
        ) from None
    if not isinstance(doc, dict):
        raise InputError(f"{path}: expected a JSON object ({what}), got {type(doc).__name__}")
    return doc


def _open_nonblocking(path: Path) -> BinaryIO:
    """Open a pipe or FIFO without blocking on a missing writer, then read it blocking: a FIFO
    nobody writes to reads as empty instead of hanging."""
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    flags = fcntl.fcntl(fd, fcntl.F_GETFL)
    fcntl.fcntl(fd, fcntl.F_SETFL, flags & ~os.O_NONBLOCK)
    return os.fdopen(fd, "rb")


def spool_stream(path: Path | None, dest_dir: Path, what: str, bound: Bound = LOG_MB) -> Path:
    """Copy a pipe (``path`` None: stdin) once into ``dest_dir``; the regular file's path.

    At most ``bound`` MiB are read; more is an InputError.  A regular ``path`` is returned
    as it is (after the size check).
    """
    import sys

    limit = bound.value * _MiB
    if path is not None:
        st = _stat(path, what)
        if stat.S_ISREG(st.st_mode):
            _check_stat(path, what, bound)
            return path
        if stat.S_ISDIR(st.st_mode):
            raise InputError(f"{path}: expected a {what}, got a directory")
        try:
            src: BinaryIO = _open_nonblocking(path)
        except OSError as exc:
            raise InputError(f"{path}: expected a readable {what}, got {exc.strerror}") from None
    else:
        src = sys.stdin.buffer
    name = "stdin" if path is None else path.name or "input"
    fd, tmp = tempfile.mkstemp(prefix=f"{name}.", suffix=".spool", dir=dest_dir)
    copied = 0
    try:
        with os.fdopen(fd, "wb") as out:
            while True:
                chunk = src.read(1 << 16)
                if not chunk:
                    break
                copied += len(chunk)
                if copied > limit:
                    raise InputError(
                        f"{path or 'stdin'}: {what} exceeds the bound of {bound.value} MiB "
                        f"(set {bound.env} to raise it)"
                    )
                out.write(chunk)
    finally:
        if path is not None:
            src.close()
    return Path(tmp)
