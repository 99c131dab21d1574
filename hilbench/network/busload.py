"""The bus load of a recorded log (``hilbench busload``; docs/network.md, "hilbench busload").

Every frame's exact length (:mod:`hilbench.network.framelen`, the count of can-utils'
``canbusload -e`` for classic frames) and its time on the wire at the given bit rates (the data
phase of an FD frame with BRS at the data bit rate):

* intervals of ``interval_ms`` start at the first frame's timestamp; a frame counts whole in
  the interval of its timestamp (as canbusload counts a frame in the second it is received);
  an interval's load is its frames' wire time over the interval's length;
* ``load_mean`` is the total wire time over the log's span (first to last timestamp, plus the
  first frame's own wire time, which precedes its timestamp: a log's timestamps mark the end of
  reception);
* ``load_max`` is the largest load of a complete interval (the log ends inside the last
  interval, so that one is partial and counts only when it is the only one);
* a timestamp earlier than the one before it (merged channels) counts in the current interval.

Memory: one number per interval; a log whose span would need more than
:data:`MAX_INTERVALS` intervals is refused (raise ``--interval-ms``).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

from hilbench.errors import InputError
from hilbench.network.framelen import wire_bits
from hilbench.network.logread import iter_log, wire_frame
from hilbench.scenario.network import MAX_BITRATE, MAX_DATA_BITRATE

__all__ = [
    "MAX_DILATION",
    "MAX_INTERVALS",
    "BusLoad",
    "LoadMeter",
    "TooManyIntervalsError",
    "check_rates",
    "log_busload",
]

#: Most intervals one busload keeps (10 million: an hour at 0.36 ms, ~80 MB of floats).
MAX_INTERVALS = 10_000_000


@dataclass(frozen=True)
class BusLoad:
    """The load of one log: totals, the mean and peak share, and each interval's share."""

    frames: int
    bits: int
    nominal_bits: int
    data_bits: int
    wire_s: float
    span_s: float
    bitrate: int
    data_bitrate: int
    interval_ms: float
    load_mean: float
    load_max: float
    intervals: list[float]
    dilation: float = 1.0

    def as_json(self) -> dict[str, object]:
        """The ``--json`` document (``bits``, ``frames``, ``load_mean``, ``load_max``,
        ``intervals`` and the rest)."""
        return {
            "frames": self.frames,
            "bits": self.bits,
            "nominal_bits": self.nominal_bits,
            "data_bits": self.data_bits,
            "wire_s": self.wire_s,
            "span_s": self.span_s,
            "bitrate": self.bitrate,
            "data_bitrate": self.data_bitrate,
            "interval_ms": self.interval_ms,
            "load_mean": self.load_mean,
            "load_max": self.load_max,
            "intervals": self.intervals,
            "dilation": self.dilation,
        }


def check_rates(bitrate: int, data_bitrate: int | None, interval_ms: float) -> int:
    """The data bit rate (``None``: the nominal) after checking all three; InputError naming
    the option otherwise."""
    if not 0 < bitrate <= MAX_BITRATE:
        raise InputError(f"--bitrate: expected a bit rate in (0, {MAX_BITRATE}], got {bitrate}")
    data = bitrate if data_bitrate is None else data_bitrate
    if not 0 < data <= MAX_DATA_BITRATE:
        raise InputError(
            f"--data-bitrate: expected a bit rate in (0, {MAX_DATA_BITRATE}], got {data}"
        )
    if data < bitrate:
        raise InputError(
            f"--data-bitrate: expected a data bit rate >= the nominal {bitrate}, got {data}"
        )
    if not (math.isfinite(interval_ms) and interval_ms > 0):
        raise InputError(f"--interval-ms: expected a number > 0, got {interval_ms}")
    return data


MAX_DILATION = 1000.0
"""The largest ``--dilation`` (the scenario's ``clock.dilation`` bound)."""


class TooManyIntervalsError(ValueError):
    """A frame beyond an unbounded :class:`LoadMeter`'s ``max_intervals``."""


class LoadMeter:
    """The load figures of :func:`log_busload`, fed one frame at a time (the rules of the
    module docstring): ``hilbench busload`` and the live view's bus load are this one count.

    ``keep``: how many complete intervals to remember (None: all, up to ``max_intervals``,
    else ValueError; a number: the newest ones, for a view that runs for hours).
    """

    def __init__(
        self,
        bitrate: float,
        data_bitrate: float,
        interval_s: float,
        *,
        keep: int | None = None,
        max_intervals: int = MAX_INTERVALS,
    ) -> None:
        self.bitrate = bitrate
        self.data_bitrate = data_bitrate
        self.width = interval_s
        self.keep = keep
        self.max_intervals = max_intervals
        self.frames = self.nominal_bits = self.data_bits = 0
        self.wire_s = self._first_wire = 0.0
        self._t0 = self._t_last = 0.0
        self._busy: deque[float] | list[float] = [] if keep is None else deque(maxlen=keep + 1)
        self._k0 = 0  # the interval index of self._busy[0]
        self._max_complete = 0.0

    def add(self, t: float, nominal_bits: int, data_bits: int) -> float:
        """Count one frame logged at ``t`` (s); its wire time, s."""
        if not math.isfinite(t):
            raise ValueError(f"expected a finite timestamp, got {t}")
        seconds = nominal_bits / self.bitrate + data_bits / self.data_bitrate
        if self.frames == 0:
            self._t0 = self._t_last = t
            self._first_wire = seconds
        self._t_last = max(self._t_last, t)
        k = int((self._t_last - self._t0) // self.width)
        busy = self._busy
        if self.keep is None and k >= self.max_intervals:
            raise TooManyIntervalsError(f"interval {k} beyond {self.max_intervals}")
        end = self._k0 + len(busy)  # one past the newest interval held
        if k >= end:
            if busy:  # the open interval completes (and the empty ones up to k, zeros)
                self._max_complete = max(self._max_complete, busy[-1] / self.width)
            gap = k + 1 - end
            if self.keep is not None and gap > self.keep + 1:  # a jump: zeros in between
                busy.clear()
                gap = self.keep + 1
            busy.extend([0.0] * gap)  # a bounded deque forgets its oldest
            self._k0 = k + 1 - len(busy)
        busy[k - self._k0] += seconds
        self.frames += 1
        self.nominal_bits += nominal_bits
        self.data_bits += data_bits
        self.wire_s += seconds
        return seconds

    @property
    def span_s(self) -> float:
        """First to last timestamp, plus the first frame's own wire time."""
        return self._t_last - self._t0 + self._first_wire if self.frames else 0.0

    @property
    def mean(self) -> float | None:
        """Total wire time over the span (None before a frame)."""
        return self.wire_s / self.span_s if self.frames and self.span_s > 0 else None

    def intervals(self) -> list[float]:
        """Each interval's load held (the last one still open)."""
        return [b / self.width for b in self._busy]

    @property
    def last_complete(self) -> float | None:
        """The load of the newest complete interval (None while only one is open)."""
        return self._busy[-2] / self.width if len(self._busy) > 1 else None

    @property
    def start_s(self) -> float:
        """The first frame's timestamp (0 before one)."""
        return self._t0

    @property
    def max_complete(self) -> float | None:
        """The largest load of a complete interval; the open one's while it is the only one
        (as :func:`log_busload` has it); None before a frame."""
        if self._k0 + len(self._busy) > 1:
            return self._max_complete
        return self._busy[0] / self.width if self._busy else None


def log_busload(
    path: Path,
    *,
    bitrate: int,
    data_bitrate: int | None = None,
    interval_ms: float = 1000.0,
    stream: BinaryIO | None = None,
    dilation: float = 1.0,
) -> BusLoad:
    """The :class:`BusLoad` of the log at ``path`` (``stream``: read that instead, e.g.
    stdin; see :func:`hilbench.network.logread.iter_log`).  ``dilation``: the log's stamps
    are the wall time of a bench run dilated that many times (``clock.dilation``), so every
    bit took that many nominal bit times.  A junk log, bad rates or a log of no frames are an
    InputError."""
    data_rate = check_rates(bitrate, data_bitrate, interval_ms)
    if not (math.isfinite(dilation) and 0 < dilation <= MAX_DILATION):
        raise InputError(f"--dilation: expected a number in (0, {MAX_DILATION:g}], got {dilation}")
    meter = LoadMeter(bitrate / dilation, data_rate / dilation, interval_ms / 1000.0)
    for msg in iter_log(path, stream=stream):
        try:
            frame = wire_frame(msg)
            bits = wire_bits(frame)
        except ValueError as exc:
            raise InputError(
                f"{path}: frame {meter.frames + 1}: expected a CAN frame, {exc}"
            ) from None
        try:
            meter.add(frame.t_queued, bits[0], bits[1])
        except TooManyIntervalsError:
            raise InputError(
                f"{path}: expected a log of at most {MAX_INTERVALS:,} intervals of "
                f"{interval_ms:g} ms, got one spanning {frame.t_queued - meter.start_s:.6g} s "
                "(raise --interval-ms)"
            ) from None
        except ValueError as exc:
            raise InputError(f"{path}: frame {meter.frames + 1}: {exc}") from None
    if meter.frames == 0:
        raise InputError(f"{path}: expected a CAN log with at least one frame, got none")
    loads = meter.intervals()
    complete = loads[:-1] if len(loads) > 1 else loads  # the last one ends with the log
    return BusLoad(
        frames=meter.frames,
        bits=meter.nominal_bits + meter.data_bits,
        nominal_bits=meter.nominal_bits,
        data_bits=meter.data_bits,
        wire_s=meter.wire_s,
        span_s=meter.span_s,
        bitrate=bitrate,
        data_bitrate=data_rate,
        interval_ms=interval_ms,
        load_mean=meter.wire_s / meter.span_s,
        load_max=max(complete),
        intervals=loads,
        dilation=dilation,
    )
