"""candump ``-L`` log files: a streaming writer (a ``can.Listener``) and the one reader.

One line per frame, exactly as can-utils' ``candump -L`` writes it::

    (1700000000.123456) vcan0 123#DEADBEEF      classic data frame (3 hex digits: 11-bit ID)
    (1700000000.123456) vcan0 12345678#00       extended ID (8 hex digits)
    (1700000000.123456) vcan0 123#R             remote frame (R<dlc> when dlc > 0)
    (1700000000.123456) vcan0 0A0##5A1B2...     CAN FD, one hex flag digit (1 BRS, 2 ESI, 4 FDF)

``canplayer``, ``log2asc``, ``cantools decode`` and python-can's ``CanutilsLogReader`` read it.
In lockstep the stamp is virtual: pass ``clock`` (returning the virtual time t in s) and the
line stamp is ``epoch + t``, computed in integer microseconds, so a log is byte-for-byte
deterministic.  Otherwise the frame's own ``timestamp`` is written.
"""

from __future__ import annotations

import re
import threading
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from io import TextIOWrapper
from pathlib import Path
from types import TracebackType
from typing import TextIO

import can
from can.io.canutils import CanutilsLogReader

from hilbench.errors import BusError, InputError
from hilbench.limits import LOG_MB, open_input

__all__ = [
    "VIRTUAL_EPOCH_S",
    "CandumpLogWriter",
    "CandumpParser",
    "check_candump_line",
    "format_candump_line",
    "parse_candump_lines",
    "read_candump_log",
]

#: Base epoch of virtual log stamps: 2023-11-14T22:13:20Z (absolute, so tools treat the stamps
#: as wall-clock ones; a fixed value, so logs are reproducible).
VIRTUAL_EPOCH_S = 1_700_000_000

_CAN_ERR_FLAG = 0x20000000
_CANFD_BRS = 0x01
_CANFD_ESI = 0x02
#: linux/can.h CANFD_FDF: the kernel (6.x) marks every CAN FD frame it hands a reader with it,
#: and candump prints the low nibble of the frame's flags as they came (can-utils lib.c,
#: ``hex_asc_upper[cf->flags & 0xF]``), so a BRS frame is ``##5``.  Written the same way, a
#: bus.log diffs clean against a candump capture; readers take ``##1`` and ``##5`` alike.
_CANFD_FDF = 0x04


def _stamp(us: int) -> str:
    sec, frac = divmod(us, 1_000_000)
    return f"({sec}.{frac:06d})"


def format_candump_line(msg: can.Message, channel: str, stamp_us: int) -> str:
    """One ``candump -L`` line (with the trailing ``\\n``) for ``msg`` at ``stamp_us`` (us)."""
    if msg.is_error_frame:
        ident = f"{_CAN_ERR_FLAG | (msg.arbitration_id & 0x1FFFFFFF):08X}"
    elif msg.is_extended_id:
        ident = f"{msg.arbitration_id:08X}"
    else:
        ident = f"{msg.arbitration_id:03X}"
    if msg.is_remote_frame:
        body = "#R" + (f"{msg.dlc:X}" if msg.dlc else "")
    elif msg.is_fd:
        flags = (
            _CANFD_FDF
            | (_CANFD_BRS if msg.bitrate_switch else 0)
            | (_CANFD_ESI if msg.error_state_indicator else 0)
        )
        body = f"##{flags:X}{bytes(msg.data).hex().upper()}"
    else:
        body = f"#{bytes(msg.data).hex().upper()}"
    return f"{_stamp(stamp_us)} {channel} {ident}{body}\n"


class CandumpLogWriter(can.Listener):
    """Streams every frame to ``path`` in ``candump -L`` format.

    ``channel_name`` is written as the interface of every line.  ``clock`` (virtual time in
    s) and ``epoch_s`` make deterministic stamps; without ``clock`` the frame's
    ``timestamp`` is used.  The file is flushed every ``flush_every`` frames and on close,
    so a crash loses at most that many lines.  Thread-safe (a ``can.Notifier`` may call it).
    """

    def __init__(
        self,
        path: str | Path,
        channel_name: str = "vcan0",
        *,
        clock: Callable[[], float] | None = None,
        epoch_s: int = VIRTUAL_EPOCH_S,
        flush_every: int = 16,
    ) -> None:
        if not channel_name or any(c.isspace() for c in channel_name):
            raise BusError(f"candump channel name must be one word, got {channel_name!r}")
        self.path = Path(path)
        self.channel_name = channel_name
        self._clock = clock
        self._epoch_us = int(epoch_s) * 1_000_000
        self._flush_every = max(1, flush_every)
        self._lock = threading.Lock()
        self._pending = 0
        self.frames = 0
        try:
            self._file: TextIO | None = self.path.open("w", encoding="ascii", newline="\n")
        except OSError as exc:
            raise BusError(f"cannot open candump log {self.path}: {exc}") from exc

    def on_message_received(self, msg: can.Message) -> None:
        """Write one frame (the ``can.Listener`` hook)."""
        if self._clock is not None:
            stamp_us = self._epoch_us + round(self._clock() * 1e6)
        else:
            stamp_us = round(msg.timestamp * 1e6)
        line = format_candump_line(msg, self.channel_name, stamp_us)
        with self._lock:
            if self._file is None:
                raise BusError(f"candump log {self.path} is closed")
            self._file.write(line)
            self.frames += 1
            self._pending += 1
            if self._pending >= self._flush_every:
                self._file.flush()
                self._pending = 0

    def write(self, msg: can.Message) -> None:
        """Alias of :meth:`on_message_received`."""
        self.on_message_received(msg)

    def flush(self) -> None:
        """Flush written lines to the OS."""
        with self._lock:
            if self._file is not None:
                self._file.flush()
                self._pending = 0

    def stop(self) -> None:
        """Flush and close (idempotent; the ``can.Listener`` hook)."""
        with self._lock:
            if self._file is not None:
                self._file.close()
                self._file = None

    close = stop

    def __enter__(self) -> CandumpLogWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()


_LINE = re.compile(r"\((\d{1,12})\.(\d{1,9})\) (\S{1,64}) ([0-9A-Fa-f]+)(##?)(\S*)")
_HEX = re.compile(r"[0-9A-Fa-f]*")
_FD_LENGTHS = frozenset((*range(9), 12, 16, 20, 24, 32, 48, 64))
_ID_FLAGS = 0xE0000000  # EFF/RTR/ERR flag bits of a kernel CAN ID; candump prints ERR only


def check_candump_line(line: str) -> str | None:
    """Why ``line`` (without its newline) is not a ``candump -L`` frame, or None when it is.

    Stricter than python-can's reader, which accepts odd-length hex, 12-byte classic frames,
    13-byte FD frames and IDs beyond 11/29 bits without a word.
    """
    m = _LINE.fullmatch(line)
    if m is None:
        return "expected '(SECONDS.MICROSECONDS) INTERFACE ID#DATA'"
    ident, sep, body = m.group(4), m.group(5), m.group(6)
    value = int(ident, 16)
    if len(ident) == 3:
        if value > 0x7FF:
            return f"ID {ident} is outside 11 bits (standard IDs are 000..7FF)"
    elif len(ident) == 8:
        if value & _ID_FLAGS & ~_CAN_ERR_FLAG:
            return f"ID {ident} is outside 29 bits"
    else:
        return f"expected a 3-digit (11-bit) or 8-digit (29-bit) hex ID, got {ident!r}"
    if sep == "##":
        if not body or body[0] not in "01234567":  # BRS 1 | ESI 2 | FDF 4 (linux/can.h)
            return "expected a CAN FD flags digit 0-7 after '##'"
        data = body[1:]
        what = "CAN FD"
    else:
        if body[:1] in ("R", "r"):
            rest = body[1:]
            if rest and (len(rest) != 1 or rest not in "012345678"):
                return f"expected R or R0..R8 for a remote frame, got {body!r}"
            return None
        data = body  # (no candump "_DLC" suffix: python-can's reader cannot read it)
        what = "classic CAN"
    if _HEX.fullmatch(data) is None:
        return f"expected hex data, got {data!r}"
    if len(data) % 2:
        return f"expected whole bytes, got an odd number ({len(data)}) of hex digits"
    n = len(data) // 2
    if what == "classic CAN" and n > 8:
        return f"expected at most 8 data bytes in a classic CAN frame, got {n}"
    if what == "CAN FD" and n not in _FD_LENGTHS:
        return f"expected a CAN FD length (0..8, 12, 16, 20, 24, 32, 48, 64), got {n} bytes"
    return None


class _Feed:
    """The one line python-can's reader is to parse next (it asks only after each frame)."""

    def __init__(self) -> None:
        self.lines: deque[str] = deque()

    def read(self, size: int = -1) -> str:  # pragma: no cover - python-can only iterates
        raise OSError("line access only")

    def __iter__(self) -> Iterator[str]:
        return self

    def __next__(self) -> str:
        if not self.lines:
            raise StopIteration
        return self.lines.popleft()

    def close(self) -> None:
        self.lines.clear()


class CandumpParser:
    """``candump -L`` lines to frames, one at a time: :func:`check_candump_line`, then
    python-can's ``CanutilsLogReader`` (its stamps, channels and flags).  The one parser of
    the package: :func:`read_candump_log` and the live view (docs/toolbox.md) use it."""

    def __init__(self) -> None:
        self._feed = _Feed()
        self._reader: Iterator[can.Message] | None = None

    def parse(self, line: str) -> can.Message | str | None:
        """The frame of ``line``; None for a blank line; else why it is not a frame (str)."""
        text = line.rstrip("\r\n")
        if not text.strip():
            return None
        why = check_candump_line(text)
        if why is not None:
            return why
        if self._reader is None:
            self._reader = iter(CanutilsLogReader(self._feed))  # type: ignore[arg-type]
        self._feed.lines.append(text + "\n")
        try:
            return next(self._reader)
        except (ValueError, IndexError, StopIteration) as exc:  # pragma: no cover - checked
            self._reader = None
            self._feed.close()
            return f"python-can cannot read it ({exc})"


def parse_candump_lines(lines: Iterable[str]) -> Iterator[can.Message | None]:
    """The frames of ``candump -L`` lines in order; None for each line that is not one (blank
    lines skipped)."""
    parser = CandumpParser()
    for line in lines:
        got = parser.parse(line)
        if got is not None:
            yield None if isinstance(got, str) else got


def _complete_lines(fh: TextIO, on_truncated: Callable[[str], None] | None) -> Iterator[str]:
    """The lines of ``fh`` without a last line that lacks its newline (given to
    ``on_truncated``)."""
    for line in fh:
        if line.endswith("\n"):
            yield line
        elif on_truncated is not None:
            on_truncated(line)


def read_candump_log(
    path: str | Path,
    *,
    skip_truncated: bool = False,
    on_truncated: Callable[[str], None] | None = None,
) -> Iterator[can.Message]:
    """The frames of a ``candump -L`` log, in order (:class:`CandumpParser`).

    Streams the file; the stamps are the logged ones (s).  A malformed line is an InputError
    naming the file and the line number.  With ``skip_truncated`` a last line without its
    newline (a writer killed mid-line) is skipped and passed to ``on_truncated`` instead of
    failing the read.
    """
    raw = open_input(Path(path), "candump log", LOG_MB)
    with TextIOWrapper(raw, encoding="ascii", errors="replace", newline="\n") as fh:
        source: Iterable[str] = _complete_lines(fh, on_truncated) if skip_truncated else fh
        parser = CandumpParser()
        for n, line in enumerate(source, start=1):
            got = parser.parse(line)
            if isinstance(got, str):
                text = line.rstrip("\r\n")
                shown = text if len(text) <= 60 else text[:57] + "..."
                raise InputError(f"{path}: line {n}: {got}, got {shown!r}")
            if got is not None:
                yield got
