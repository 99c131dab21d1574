"""A CANoe-ready Vector ASC writer: python-can's ``ASCWriter`` with its pitfalls fixed.

What python-can 4.6's writer does, and what this subclass changes (see docs/toolbox.md):

* ``date`` header: python-can writes the wall-clock time of the export; here it is the start
  of measurement (the first frame's stamp, floored to the millisecond), in the form
  ``date Tue Nov 14 22:13:20.000 2023``: English day and month names whatever the locale,
  exactly three millisecond digits (CANoe 14 rejects six, python-can issue #1315).
* a ``// version 9.0.0`` comment after ``internal events logged``, as CANoe writes it, for the
  line layouts used here (those of Vector's own v9 sample files), and ``//`` comment lines
  naming the channel and the DBC messages.
* ``Begin Triggerblock`` carries the same date as ``date``; every event stamp is relative to
  it, computed in integer microseconds (python-can subtracts floats; its ``started`` is the
  unfloored first stamp while the header holds only milliseconds, so a reader that adds the
  header date back is off by up to 1 ms).
* CAN FD frames are ``CANFD`` lines carrying the DBC message name in the SymbolicName column
  (python-can leaves it empty); classic lines have no name field in the format.
* an empty export still gets a well-formed ``Begin Triggerblock`` ... ``End TriggerBlock``.

The ASC format has no time zone: like CANoe, the header is local time of this host.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from datetime import datetime
from pathlib import Path
from typing import TextIO

import can
from can.io.generic import TextIOMessageWriter
from can.util import channel2int, len2dlc

__all__ = ["ASC_FORMAT_VERSION", "CanoeAscWriter", "asc_date"]

#: The ASC format version declared in the ``// version`` comment.
ASC_FORMAT_VERSION = "9.0.0"

_DAYS = ("Mon", "Tue", "Wed", "Thu", "Fri", "Sat", "Sun")
_MONTHS = ("Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec")

# Vector's CANFD event: channel, dir, id, symbolic name, BRS, ESI, DLC code, data length,
# data, message duration [ns], message length [bit], flags, CRC, 4 bit-timing words.
_FD_LINE = (
    "CANFD {channel:>3} {dir:<4} {id:>8}  {name:<32} {brs} {esi} {dlc:x} {length:>2} {data}"
    " {duration:>8} {bits:>4} {flags:>8X} {crc:>8} {bt:>8} {bt:>8} {bt:>8} {bt:>8}"
)
_FDF, _BRS, _ESI = 1 << 12, 1 << 13, 1 << 14


def asc_date(dt: datetime) -> str:
    """``dt`` as an ASC header date: ``Tue Nov 14 22:13:20.000 2023`` (locale-independent)."""
    ms = dt.microsecond // 1000
    return (
        f"{_DAYS[dt.weekday()]} {_MONTHS[dt.month - 1]} {dt.day:02d} "
        f"{dt.hour:02d}:{dt.minute:02d}:{dt.second:02d}.{ms:03d} {dt.year}"
    )


class CanoeAscWriter(can.ASCWriter):
    """Writes an ASC file that CANoe/CANalyzer open (and ``can.ASCReader`` reads back).

    ``start_s`` is the start of measurement (s, Unix time; pass the log's earliest stamp):
    it is floored to the millisecond, written as the header date, and every event is stamped
    relative to it.  ``names`` maps (arbitration id, extended) to a DBC message name for the
    SymbolicName column of CANFD lines; ``comments`` become ``//`` header lines.  Messages
    whose ``channel`` is an int ``c`` are written on ASC channel ``c + 1`` (python-can's
    convention), others on ``channel``.
    """

    def __init__(
        self,
        file: str | Path | TextIO,
        *,
        start_s: float,
        channel: int = 1,
        names: Mapping[tuple[int, bool], str] | None = None,
        comments: Sequence[str] = (),
    ) -> None:
        # Skip ASCWriter.__init__: it writes the header with datetime.now() at once.
        TextIOMessageWriter.__init__(self, file, mode="w")
        self.channel = channel
        self._start_us = (round(start_s * 1e6) // 1000) * 1000
        self._names = dict(names or {})
        self.started = self.last_timestamp = self._start_us / 1e6
        self.header_written = False
        date = asc_date(datetime.fromtimestamp(self._start_us / 1e6))
        self._date = date
        self.file.write(f"date {date}\n")
        self.file.write("base hex  timestamps absolute\n")
        self.file.write("internal events logged\n")
        self.file.write(f"// version {ASC_FORMAT_VERSION}\n")
        for line in comments:
            self.file.write(f"// {line}\n")

    def _begin(self) -> None:
        if not self.header_written:
            self.header_written = True
            self.file.write(f"Begin Triggerblock {self._date}\n")
            self.file.write(f"{self._stamp(self._start_us)} Start of measurement\n")

    @staticmethod
    def _stamp_of(rel_us: int) -> str:
        sec, frac = divmod(max(rel_us, 0), 1_000_000)
        return f"{sec:>4}.{frac:06d}"

    def _stamp(self, abs_us: int) -> str:
        return self._stamp_of(abs_us - self._start_us)

    def log_event(self, message: str, timestamp: float | None = None) -> None:
        """One event line at ``timestamp`` (absolute s; None: the previous event's time)."""
        if not message:
            return
        self._begin()
        if timestamp is not None:
            self.last_timestamp = timestamp
        self.file.write(f"{self._stamp(round(self.last_timestamp * 1e6))} {message}\n")

    def on_message_received(self, msg: can.Message) -> None:
        """Write one frame: CANFD line for FD frames, python-can's line otherwise."""
        if not msg.is_fd or msg.is_error_frame:
            super().on_message_received(msg)
            return
        number = channel2int(msg.channel)
        channel = self.channel if number is None else number + 1
        flags = _FDF | (_BRS if msg.bitrate_switch else 0)
        flags |= _ESI if msg.error_state_indicator else 0
        ident = f"{msg.arbitration_id:X}" + ("x" if msg.is_extended_id else "")
        line = _FD_LINE.format(
            channel=channel,
            dir="Rx" if msg.is_rx else "Tx",
            id=ident,
            name=self._names.get((msg.arbitration_id, msg.is_extended_id), ""),
            brs=int(msg.bitrate_switch),
            esi=int(msg.error_state_indicator),
            dlc=len2dlc(len(msg.data)),
            length=len(msg.data),
            data=bytes(msg.data).hex(" ").upper(),
            duration=0,
            bits=0,
            flags=flags,
            crc=0,
            bt=0,
        )
        self.log_event(line, msg.timestamp)

    def stop(self) -> None:
        """Close the trigger block (written even when no frame came) and the file."""
        if not self.file.closed:
            self._begin()
        super().stop()
