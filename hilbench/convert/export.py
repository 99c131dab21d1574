"""Export a candump ``-L`` log to BLF, ASC, CSV or MF4 with python-can's writers.

Two streaming passes (memory flat for any log length): :func:`~hilbench.convert.logscan.scan_log`
finds interfaces, IDs and the start of measurement, then every frame goes to the writer with
its ``channel`` set to the interface's tool channel number (1-based, see
:func:`~hilbench.convert.logscan.assign_channels`).  What each format carries:

=========  =======  ==========  ==============  =========================================
format     channel  FD/BRS/ESI  stamp           message names
=========  =======  ==========  ==============  =========================================
blf        yes      yes         1 ns (float)    no field (give CANoe the DBC)
asc        yes      yes         1 us            CANFD lines (SymbolicName); header comments
csv        no       no          float repr      no (python-can's fixed 7 columns)
csv -d     yes      yes         1 us            ``name`` column + one column per signal
mf4        yes      yes         float           DBC attached to the file
=========  =======  ==========  ==============  =========================================

``csv`` is python-can's ``CSVWriter`` format exactly (re-read by ``can.CSVReader`` and
``can.logconvert``); ``--decoded`` is :class:`~hilbench.convert.signals_csv.SignalCsvWriter`.
"""

from __future__ import annotations

import contextlib
import importlib.util
import io
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, TextIO

import can
import cantools
import numpy as np
from can.util import channel2int, len2dlc
from cantools.database.can import Database
from cantools.database.errors import UnsupportedDatabaseFormatError

from hilbench import __version__
from hilbench.bus.codec import DEFAULT_DBC
from hilbench.bus.log import read_candump_log
from hilbench.constants import ExportFormat
from hilbench.convert.asc import CanoeAscWriter
from hilbench.convert.logscan import (
    LogSummary,
    assign_channels,
    interface_of,
    scan_log,
)
from hilbench.convert.signals_csv import SignalCsvWriter
from hilbench.errors import ConfigError, InputError
from hilbench.limits import DBC_MB, open_input

__all__ = [
    "MF4_EXTRA",
    "ExportFormat",
    "ExportResult",
    "default_out_path",
    "export_log",
    "load_names_database",
]

#: The optional extra that brings asammdf (MF4 export).
MF4_EXTRA = "mf4"


@dataclass(frozen=True, slots=True)
class ExportResult:
    """What an export wrote: ``out`` (None: a stream), format, frames, channel numbers."""

    out: Path | None
    fmt: ExportFormat
    decoded: bool
    frames: int
    channels: dict[str, int] = field(default_factory=dict)
    summary: LogSummary | None = None


class _KeepOpen(io.TextIOBase):
    """A text stream proxy whose ``close`` only flushes (python-can writers close files)."""

    def __init__(self, inner: TextIO) -> None:
        super().__init__()
        self._inner = inner

    def write(self, s: str, /) -> int:
        return self._inner.write(s)

    def flush(self) -> None:
        self._inner.flush()

    def close(self) -> None:
        if not self.closed:
            self._inner.flush()
        super().close()


class _Mf4Writer(can.MF4Writer):
    """python-can's MF4 writer with the measurement start at ``start_s``, and batched.

    python-can stamps the MDF header with ``datetime.now()`` and stores every frame relative
    to it, so an old log would get negative times; here the header is the log's first stamp
    (UTC, as MDF 4 stores it).  python-can appends one row per frame (about 6000 frames/s);
    data frames are buffered here and appended :data:`BATCH` rows at a time (same rows, same
    ``CAN_DataFrame`` group).  Remote and error frames go through python-can unchanged.
    """

    BATCH = 4096

    def __init__(
        self,
        file: Path,
        *,
        start_s: float,
        database: Path | None,
        comments: Sequence[str] = (),
    ) -> None:
        super().__init__(file, database=database)
        self._mdf.header.start_time = datetime.fromtimestamp(start_s, tz=UTC)
        # the header says what wrote the file and from what, not python-can's empty defaults
        header = self._mdf.header
        header.comment = "\n".join(comments)  # first: it replaces the common properties
        header.author = f"hilbench {__version__}"
        header.project = "hilbench"
        header.subject = comments[0] if comments else "hilbench export"

        self._start_time = self.last_timestamp = start_s
        from can.io.mf4 import STD_DTYPE  # defined only when asammdf imports

        self._rows = np.zeros(self.BATCH, dtype=STD_DTYPE)
        self._stamps = np.zeros(self.BATCH, dtype="<f8")
        self._n = 0

    def on_message_received(self, msg: can.Message) -> None:
        if msg.is_remote_frame or msg.is_error_frame:
            super().on_message_received(msg)
            return
        self.last_timestamp = max(self.last_timestamp, msg.timestamp)
        row = self._rows[self._n]
        row["CAN_DataFrame.BusChannel"] = channel2int(msg.channel) or 0
        row["CAN_DataFrame.ID"] = msg.arbitration_id
        row["CAN_DataFrame.IDE"] = int(msg.is_extended_id)
        row["CAN_DataFrame.Dir"] = 0 if msg.is_rx else 1
        data = bytes(msg.data)
        row["CAN_DataFrame.DataLength"] = len(data)
        row["CAN_DataFrame.DataBytes"][: len(data)] = list(data)
        row["CAN_DataFrame.DLC"] = len2dlc(len(data)) if msg.is_fd else msg.dlc
        row["CAN_DataFrame.EDL"] = int(msg.is_fd)
        row["CAN_DataFrame.BRS"] = int(msg.is_fd and msg.bitrate_switch)
        row["CAN_DataFrame.ESI"] = int(msg.is_fd and msg.error_state_indicator)
        self._stamps[self._n] = msg.timestamp - self._start_time
        self._n += 1
        if self._n == self.BATCH:
            self._flush_rows()

    def _flush_rows(self) -> None:
        if self._n:
            n = self._n
            self._mdf.extend(0, [(self._stamps[:n].copy(), None), (self._rows[:n].copy(), None)])
            self._rows[:n] = np.zeros(n, dtype=self._rows.dtype)
            self._n = 0

    def stop(self) -> None:
        self._flush_rows()
        super().stop()


def load_names_database(path: str | Path) -> Database:
    """A cantools database for names and decoding (any DBC/ARXML/KCD/SYM; not strict)."""
    try:  # a regular file, bounded: no FIFO hang, no 2 GB parse
        open_input(Path(path), "CAN database", DBC_MB).close()
    except InputError as exc:
        raise InputError(f"cannot load the database: {exc}") from None
    try:
        db = cantools.database.load_file(str(path), strict=False)
    except (OSError, UnsupportedDatabaseFormatError, ValueError) as exc:
        raise ConfigError(f"{path}: cannot load the database: {exc}") from exc
    if not isinstance(db, Database):
        raise ConfigError(f"{path}: not a CAN database")
    return db


def _check_out_file(out: Path) -> None:
    """An output file path we can write: not a directory, in an existing directory."""
    if out.is_dir():
        raise InputError(f"--out {out}: expected a file, got a directory")
    if not out.parent.is_dir():
        raise InputError(f"--out {out}: expected a file in an existing directory")
    if out.exists() and not out.is_file():
        raise InputError(f"--out {out}: expected a regular file, got a pipe, device or socket")


def default_out_path(log: Path, fmt: ExportFormat, *, decoded: bool = False) -> Path:
    """``run.log`` -> ``run.blf`` / ``run.asc`` / ``run.csv`` / ``run.mf4``; decoded CSV:
    ``run.signals.csv``."""
    if fmt is ExportFormat.CSV and decoded:
        return log.with_suffix(".signals.csv")
    return log.with_suffix(f".{fmt.value}")


def _require_mf4() -> None:
    try:
        found = importlib.util.find_spec("asammdf") is not None
    except ImportError:  # an import hook that refuses it: not usable either
        found = False
    if not found:
        raise ConfigError(
            "--to mf4 needs asammdf, which is not installed: "
            f"pip install 'hilbench[{MF4_EXTRA}]' (or pip install asammdf)"
        )


def _comments(log: Path, channels: Mapping[str, int], db: Database | None, ids: Any) -> list[str]:
    lines = [f"hilbench {__version__} export of {log.name}"]
    lines += [f"channel {n} = {name}" for name, n in sorted(channels.items(), key=lambda x: x[1])]
    if db is not None:
        for m in db.messages:
            key = (m.frame_id, bool(m.is_extended_frame))
            if key in ids:
                ident = f"{m.frame_id:08X}x" if m.is_extended_frame else f"{m.frame_id:03X}"
                kind = "CAN FD" if m.is_fd else "CAN"
                lines.append(f"message {ident} {m.name} ({kind}, {m.length} bytes)")
    return lines


def _open_writer(
    fmt: ExportFormat,
    decoded: bool,
    out: Path | TextIO,
    *,
    log: Path,
    summary: LogSummary,
    channels: dict[str, int],
    db: Database | None,
    dbc: Path | None,
) -> tuple[can.Listener, TextIO | None]:
    start = summary.first_s if summary.first_s is not None else 0.0
    if fmt is ExportFormat.CSV and decoded:
        handle: TextIO = (
            out.open("w", encoding="utf-8", newline="") if isinstance(out, Path) else out
        )
        writer = SignalCsvWriter(handle, db, start_s=start, channels=channels, ids=summary.ids)
        return writer, handle if isinstance(out, Path) else None
    target: Any = out if isinstance(out, Path) else _KeepOpen(out)
    if fmt is ExportFormat.ASC:
        names = (
            {}
            if db is None
            else {(m.frame_id, bool(m.is_extended_frame)): m.name for m in db.messages}
        )
        comments = _comments(log, channels, db, summary.ids)
        return CanoeAscWriter(target, start_s=start, names=names, comments=comments), None
    if fmt is ExportFormat.CSV:
        return can.CSVWriter(target), None
    if fmt is ExportFormat.BLF:
        return can.BLFWriter(target), None
    _require_mf4()
    comments = _comments(log, channels, db, summary.ids)
    return _Mf4Writer(target, start_s=start, database=dbc, comments=comments), None


def export_log(
    log: str | Path,
    fmt: ExportFormat | str,
    out: str | Path | TextIO | None = None,
    *,
    dbc: str | Path | None = DEFAULT_DBC,
    decoded: bool = False,
    channel_map: Mapping[str, int] | None = None,
) -> ExportResult:
    """Convert the candump ``-L`` log ``log`` to ``fmt``; return what was written.

    ``out``: a path (default :func:`default_out_path`) or, for ``asc`` and ``csv``, an open
    text stream (it is flushed, not closed).  ``dbc``: message names and decoding (None: no
    names; ``decoded`` then has only the fixed columns).  ``decoded`` only with ``csv``.
    ``channel_map``: interface name -> channel number (others numbered from 1).
    Raises :class:`ConfigError` for bad options, :class:`BusError` for an unreadable log.
    """
    log = Path(log)
    try:
        fmt = ExportFormat(fmt)
    except ValueError:
        choices = ", ".join(f.value for f in ExportFormat)
        raise ConfigError(f"unknown export format {fmt!r}; expected one of {choices}") from None
    if decoded and fmt is not ExportFormat.CSV:
        raise ConfigError("--decoded only applies to --to csv")
    if fmt is ExportFormat.MF4:
        _require_mf4()
    if isinstance(out, str):
        out = Path(out)
    if out is None:
        out = default_out_path(log, fmt, decoded=decoded)
    if not isinstance(out, Path) and fmt.binary:
        raise ConfigError(f"--to {fmt.value} is binary: give --out FILE, not a stream")
    if isinstance(out, Path) and out.resolve() == log.resolve():
        raise ConfigError(f"{out}: the output would overwrite the input log")
    dbc_path = None if dbc is None else Path(dbc)
    db = None if dbc_path is None else load_names_database(dbc_path)
    summary = scan_log(log)
    if summary.frames == 0:
        raise InputError(f"{log}: no frames; expected a candump -L log with at least one frame")
    channels = assign_channels(summary.interfaces, channel_map)
    # ASC/BLF add 1 to an int channel (python-can: interfaces count from 0); MF4 stores it as is.
    offset = 0 if fmt is ExportFormat.MF4 else 1
    final = out if isinstance(out, Path) else None
    if final is not None:
        _check_out_file(final)
        # written to a temporary sibling and renamed at the end: never a partial file
        out = final.with_name(f".{final.name}.tmp-{os.getpid()}{final.suffix}")
    try:
        writer, owned = _open_writer(
            fmt, decoded, out, log=log, summary=summary, channels=channels, db=db, dbc=dbc_path
        )
    except OSError as exc:
        raise InputError(f"{final or out}: cannot write: {exc.strerror or exc}") from exc
    frames = 0
    ok = stopped = False
    try:
        for msg in read_candump_log(log):
            if not (fmt is ExportFormat.CSV and decoded):
                msg.channel = channels.get(interface_of(msg), 1) - offset
            writer.on_message_received(msg)
            frames += 1
        stopped = True
        writer.stop()
        if owned is not None:
            owned.close()
        ok = True
    except OSError as exc:
        raise InputError(f"{final or out}: cannot write: {exc.strerror or exc}") from exc
    finally:
        if not stopped:
            with contextlib.suppress(OSError):
                writer.stop()
                if owned is not None:
                    owned.close()
        if final is not None and isinstance(out, Path):
            if ok:
                os.replace(out, final)
            else:
                out.unlink(missing_ok=True)
    out = final if final is not None else out
    return ExportResult(
        out=out if isinstance(out, Path) else None,
        fmt=fmt,
        decoded=decoded,
        frames=frames,
        channels=channels,
        summary=summary,
    )
