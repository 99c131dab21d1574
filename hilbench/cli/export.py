"""``hilbench export``: a candump ``-L`` log as BLF, ASC, CSV (raw or decoded) or MF4."""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from hilbench.cli.common import DEFAULT_DBC, QuietOpt, console, err_console, guarded
from hilbench.constants import ExportFormat
from hilbench.errors import InputError

if TYPE_CHECKING:
    from hilbench.convert.export import ExportResult

__all__ = ["export"]

LogArg = Annotated[
    Path,
    typer.Argument(
        help="candump -L log (a run's bus.log); - reads stdin.", show_default=False, metavar="LOG"
    ),
]
ToOpt = Annotated[ExportFormat, typer.Option("--to", "-t", help="Target format.")]
ExportOutOpt = Annotated[
    Path | None,
    typer.Option(
        "--out",
        "-o",
        help="Output file (default: LOG with the format's suffix; - : stdout, asc/csv only).",
    ),
]
DbcOpt = Annotated[
    Path,
    typer.Option(
        "--dbc",
        help="Database for message names and decoding.",
        show_default="dbc/hilbench.dbc",
    ),
]
NoNamesOpt = Annotated[
    bool, typer.Option("--no-dbc", help="Use no database: no names, no decoded columns.")
]
DecodedOpt = Annotated[
    bool,
    typer.Option(
        "--decoded", "-d", help="csv: one column per DBC signal (physical values) and names."
    ),
]
ChannelMapOpt = Annotated[
    str | None,
    typer.Option(
        "--channel-map",
        help="Tool channel numbers, e.g. vcan0=1,vcan1=2 (default: 1, 2, ... by first use).",
    ),
]


def _summary(res: ExportResult, log: str) -> str:
    where = res.out if res.out is not None else "stdout"
    kind = f"{res.fmt.value}{' (decoded)' if res.decoded else ''}"
    fd = res.summary.fd_frames if res.summary is not None else 0
    chans = ", ".join(f"channel {n} = {name or '(none)'}" for name, n in res.channels.items())
    return f"exported {res.frames} frames ({fd} CAN FD) from {log} to {where} as {kind}; {chans}"


def _run(
    log: Path,
    to: ExportFormat,
    out: Path | None,
    dbc: Path | None,
    decoded: bool,
    channel_map: str | None,
    quiet: bool,
    label: str,
) -> None:
    from hilbench.convert.export import export_log
    from hilbench.convert.logscan import parse_channel_map

    mapping = parse_channel_map(channel_map) if channel_map else None
    to_stdout = out is not None and str(out) == "-"
    target = sys.stdout if to_stdout else out
    fmt = to
    try:
        res = export_log(log, fmt, target, dbc=dbc, decoded=decoded, channel_map=mapping)
    except InputError as exc:
        if str(log) == label:
            raise
        raise InputError(str(exc).replace(str(log), label)) from None  # the spool's name
    if res.summary is not None and not res.summary.in_order:
        err_console.print(
            "[yellow]warning:[/] the log's stamps are not in order; frames written in log order"
        )
    if not quiet:
        text = _summary(res, label)
        if to_stdout:
            err_console.print(text, highlight=False, soft_wrap=True)
        else:
            console.print(text, highlight=False, soft_wrap=True)


@guarded
def export(
    log: LogArg,
    *,
    to: ToOpt,
    out: ExportOutOpt = None,
    dbc: DbcOpt = DEFAULT_DBC,
    no_dbc: NoNamesOpt = False,
    decoded: DecodedOpt = False,
    channel_map: ChannelMapOpt = None,
    quiet: QuietOpt = False,
) -> None:
    """Convert a candump -L LOG to BLF, ASC, CSV or MF4 (CANoe, CANalyzer, asammdf, Excel).

    Channels count from 1 (vcan0 -> channel 1); CAN FD frames stay FD (CANFD lines in ASC).

    DBC names go to ASC (CANFD lines, comments), MF4 (DBC attached) and csv --decoded.

    mf4 needs asammdf: pip install 'hilbench\\[mf4]'.  See docs/toolbox.md.
    """
    from hilbench.limits import LOG_MB, spool_stream

    database = None if no_dbc else dbc
    stdin = str(log) == "-"
    if out is None and stdin:
        out = Path("-") if not to.binary else Path(f"stdin.{to.value}")
    with tempfile.TemporaryDirectory(prefix="hilbench-export-") as tmp:
        # a pipe (-, /dev/stdin, <(...)) is read once, into a regular file: the exporter's
        # two passes then see the whole log (a FIFO nobody writes to reads as empty)
        src = spool_stream(None if stdin else log, Path(tmp), "candump log", LOG_MB)
        if out is None and src != log:
            out = Path(f"{log.name or 'stdin'}.{to.value}")
        _run(src, to, out, database, decoded, channel_map, quiet, "stdin" if stdin else str(log))
