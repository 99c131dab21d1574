"""``hilbench busload``: the bus load of a candump -L, ASC or BLF log, exactly."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from hilbench.cli.common import console, guarded

if TYPE_CHECKING:
    from rich.table import Table

    from hilbench.network.busload import BusLoad

__all__ = ["busload"]

#: Intervals the table shows (more: the summary and a pointer to --json).
SHOWN = 40


def _bar(load: float, width: int = 30) -> str:
    n = max(0, min(width, round(load * width)))
    return "#" * n + "." * (width - n)


def _table(res: BusLoad, name: str) -> Table:
    from rich.table import Table

    t = Table(title=f"bus load of {name}", show_header=True, header_style="bold")
    t.add_column("interval")
    t.add_column("start \\[s]", justify="right")
    t.add_column("load", justify="right")
    t.add_column("")
    width = res.interval_ms / 1000.0
    for k, load in enumerate(res.intervals[:SHOWN]):
        last = k == len(res.intervals) - 1
        t.add_row(
            f"{k}{' (partial)' if last else ''}", f"{k * width:.3f}", f"{load:.1%}", _bar(load)
        )
    hidden = len(res.intervals) - SHOWN
    t.caption = (
        f"{res.frames} frames, {res.bits} bits ({res.data_bits} in FD data phases) over "
        f"{res.span_s:.3f} s at {res.bitrate} bit/s (data {res.data_bitrate}); "
        f"load mean {res.load_mean:.2%}, max {res.load_max:.2%} per {res.interval_ms:g} ms"
        + (f"; {hidden} more intervals: --json lists them all" if hidden > 0 else "")
    )
    return t


@guarded
def busload(
    log: Annotated[
        Path,
        typer.Argument(
            help="candump -L, Vector ASC or BLF log; - reads stdin.",
            show_default=False,
            metavar="LOG",
        ),
    ],
    *,
    bitrate: Annotated[
        int, typer.Option("--bitrate", "-b", help="Nominal bit rate, bit/s.", show_default=False)
    ],
    data_bitrate: Annotated[
        int | None,
        typer.Option(
            "--data-bitrate",
            help="CAN FD data-phase bit rate (frames with BRS), bit/s (default: the nominal).",
        ),
    ] = None,
    interval_ms: Annotated[
        float, typer.Option("--interval-ms", help="Length of one interval, ms.")
    ] = 1000.0,
    json_out: Annotated[
        bool, typer.Option("--json", help="Print the result as JSON to stdout.")
    ] = False,
    dilation: Annotated[
        float,
        typer.Option(
            "--dilation",
            help="The log is a realtime bench run's with this clock.dilation (its stamps are "
            "wall time; each bit took that many bit times).",
        ),
    ] = 1.0,
) -> None:
    """The load LOG puts on a bus of these bit rates: exact frame lengths with stuff bits (the
    count of can-utils' canbusload -e for classic frames), CAN FD's two phases, per interval."""
    from hilbench.network.busload import log_busload

    stdin = str(log) == "-"
    res = log_busload(
        Path("stdin") if stdin else log,
        bitrate=bitrate,
        data_bitrate=data_bitrate,
        interval_ms=interval_ms,
        stream=sys.stdin.buffer if stdin else None,
        dilation=dilation,
    )
    if json_out:
        typer.echo(json.dumps(res.as_json(), sort_keys=True))
        return
    console.print(_table(res, "stdin" if stdin else str(log)))
