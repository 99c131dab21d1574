"""A wide CSV of decoded signals: one row per frame, one column per DBC signal.

For spreadsheets and pandas: physical values (cantools ``decode(scaling=True)``, value tables
not applied, so every cell is a number), a header naming message, signal and unit, e.g.
``VCU_TargetAngle.TargetAngle [rad]``.  The fixed columns come first::

    timestamp_s   absolute stamp of the frame (s, 6 decimals, as logged)
    t_s           time since the start of measurement (s, exact to 1 us)
    channel       tool channel number (1-based, as in the ASC/BLF export)
    interface     interface name in the log (vcan0)
    id            arbitration id, hex (0x0A0; 8 digits for extended ids)
    extended, fd, brs, esi   0/1 flags
    length        data bytes (12 for the FD target-angle frames)
    data          payload, upper-case hex
    name          DBC message name ("" for an ID not in the DBC)
    decode_error  why a frame of a known ID could not be decoded (wrong length ...)

A row fills only the signal columns of its own message; the others stay empty.  The signal
columns are those of the DBC messages that occur in the log, in DBC order.
"""

from __future__ import annotations

import csv
from collections.abc import Collection, Mapping
from typing import TextIO

import can
import cantools
from cantools.database.can import Database
from cantools.database.can import Message as DbcMessage

__all__ = ["FIXED_COLUMNS", "SignalCsvWriter", "format_value", "signal_column"]

FIXED_COLUMNS = (
    "timestamp_s",
    "t_s",
    "channel",
    "interface",
    "id",
    "extended",
    "fd",
    "brs",
    "esi",
    "length",
    "data",
    "name",
    "decode_error",
)


def signal_column(message: str, signal: str, unit: str | None) -> str:
    """Header of one signal column: ``Message.Signal [unit]`` (no brackets without unit)."""
    return f"{message}.{signal}" + (f" [{unit}]" if unit else "")


def format_value(value: object) -> str:
    """A decoded value as a cell: ints exact, floats with 12 significant digits."""
    if isinstance(value, bool):
        return str(int(value))
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return f"{value:.12g}"
    return str(value)


def _us_text(us: int) -> str:
    sign = "-" if us < 0 else ""
    sec, frac = divmod(abs(us), 1_000_000)
    return f"{sign}{sec}.{frac:06d}"


class SignalCsvWriter(can.Listener):
    """Streams frames as decoded CSV rows to ``file`` (an open text file, ``newline=""``).

    ``database`` decodes (None: fixed columns only); ``ids`` restricts the signal columns to
    the messages with those (arbitration id, extended) keys (None: every DBC message);
    ``channels`` maps interface names to tool channel numbers; ``start_s`` is the start of
    measurement for ``t_s``.  The file is not closed by :meth:`stop` (the caller owns it).
    """

    def __init__(
        self,
        file: TextIO,
        database: Database | None,
        *,
        start_s: float,
        channels: Mapping[str, int],
        ids: Collection[tuple[int, bool]] | None = None,
    ) -> None:
        self._file = file
        self._start_us = round(start_s * 1e6)
        self._channels = dict(channels)
        self._default_channel = min(self._channels.values(), default=1)
        self._by_key: dict[tuple[int, bool], DbcMessage] = {}
        columns = list(FIXED_COLUMNS)
        self._index: dict[tuple[str, str], int] = {}
        if database is not None:
            for m in database.messages:
                key = (m.frame_id, bool(m.is_extended_frame))
                if ids is not None and key not in ids:
                    continue
                self._by_key[key] = m
                for s in m.signals:
                    self._index[(m.name, s.name)] = len(columns)
                    columns.append(signal_column(m.name, s.name, s.unit))
        self._width = len(columns)
        self._csv = csv.writer(file, lineterminator="\n")
        self._csv.writerow(columns)
        self.rows = 0

    @property
    def width(self) -> int:
        """Number of columns."""
        return self._width

    def on_message_received(self, msg: can.Message) -> None:
        """Write one row (the ``can.Listener`` hook)."""
        row = [""] * self._width
        key = (msg.arbitration_id, bool(msg.is_extended_id))
        iface = "" if msg.channel is None else str(msg.channel)
        data = bytes(msg.data or b"")
        us = round(float(msg.timestamp) * 1e6)
        row[: len(FIXED_COLUMNS) - 2] = [
            f"{float(msg.timestamp):.6f}",
            _us_text(us - self._start_us),
            str(self._channels.get(iface, self._default_channel)),
            iface,
            f"0x{msg.arbitration_id:08X}" if msg.is_extended_id else f"0x{msg.arbitration_id:03X}",
            str(int(msg.is_extended_id)),
            str(int(msg.is_fd)),
            str(int(msg.bitrate_switch)),
            str(int(msg.error_state_indicator)),
            str(len(data) if not msg.is_remote_frame else msg.dlc),
            data.hex().upper(),
        ]
        message = None if msg.is_error_frame or msg.is_remote_frame else self._by_key.get(key)
        if message is not None:
            row[len(FIXED_COLUMNS) - 2] = message.name
            try:
                values = message.decode(data, decode_choices=False, scaling=True)
            except (cantools.database.DecodeError, ValueError) as exc:
                row[len(FIXED_COLUMNS) - 1] = str(exc).replace("\n", " ")
            else:
                if isinstance(values, dict):
                    for signal, value in values.items():
                        col = self._index.get((message.name, signal))
                        if col is not None:
                            row[col] = format_value(value)
        self._csv.writerow(row)
        self.rows += 1

    def stop(self) -> None:
        """Flush (the file stays open)."""
        self._file.flush()
