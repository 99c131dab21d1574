"""First pass over a candump ``-L`` log, and the tool channel numbers of its interfaces.

Exporters read a log twice (memory stays flat for a log of any length): this pass finds the
interfaces, the distinct IDs, the earliest stamp (the start of measurement of ASC, BLF and MF4)
and whether the stamps are in order; the second pass streams the frames into the writer.

Vector tools (CANoe, CANalyzer) and MDF number bus channels from 1; a candump log names
interfaces (``vcan0``).  :func:`assign_channels` maps every interface to a channel number:
explicit ones from a channel map (``vcan0=1,can1=2``), the others 1, 2, ... in order of first
appearance.  A bench log has one interface, which becomes channel 1.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import can

from hilbench.bus.log import read_candump_log
from hilbench.errors import ConfigError

__all__ = [
    "MAX_CHANNEL",
    "LogSummary",
    "assign_channels",
    "interface_of",
    "parse_channel_map",
    "scan_log",
]

#: Highest tool channel number (MF4 ``BusChannel`` is a uint8).
MAX_CHANNEL = 255

#: Interface name given to frames that carry none (python-can's reader drops it on error
#: frames); they go to the first channel.
_NO_INTERFACE = ""


@dataclass(frozen=True, slots=True)
class LogSummary:
    """What the first pass over a log found.

    ``interfaces`` in order of first appearance; ``ids`` the distinct (arbitration id,
    extended) pairs of data frames; ``first_s`` / ``last_s`` the smallest / largest stamp (s,
    as logged: absolute Unix time for bench logs); ``in_order`` whether every stamp is >= the
    previous line's.
    """

    frames: int
    interfaces: tuple[str, ...]
    ids: frozenset[tuple[int, bool]]
    fd_frames: int
    first_s: float | None
    last_s: float | None
    in_order: bool


def interface_of(msg: can.Message) -> str:
    """The interface name a frame was logged on (``""`` when the reader gave none)."""
    return _NO_INTERFACE if msg.channel is None else str(msg.channel)


def scan_log(path: str | Path) -> LogSummary:
    """One streaming pass over ``path`` (see :class:`LogSummary`)."""
    frames = fd = 0
    interfaces: dict[str, None] = {}
    ids: set[tuple[int, bool]] = set()
    first: float | None = None
    last: float | None = None
    previous = float("-inf")
    in_order = True
    for msg in read_candump_log(path):
        frames += 1
        interfaces.setdefault(interface_of(msg), None)
        if not (msg.is_error_frame or msg.is_remote_frame):
            ids.add((msg.arbitration_id, msg.is_extended_id))
        fd += int(msg.is_fd)
        ts = float(msg.timestamp)
        first = ts if first is None else min(first, ts)
        last = ts if last is None else max(last, ts)
        in_order = in_order and ts >= previous
        previous = ts
    return LogSummary(
        frames=frames,
        interfaces=tuple(interfaces),
        ids=frozenset(ids),
        fd_frames=fd,
        first_s=first,
        last_s=last,
        in_order=in_order,
    )


def parse_channel_map(text: str) -> dict[str, int]:
    """``"vcan0=1,can1=2"`` -> ``{"vcan0": 1, "can1": 2}`` (channels 1..255, each once)."""
    result: dict[str, int] = {}
    for item in (part.strip() for part in text.split(",")):
        if not item:
            continue
        name, sep, number = item.partition("=")
        name = name.strip()
        if not sep or not name or not number.strip().isdigit():
            raise ConfigError(f"channel map: expected NAME=N (N 1..{MAX_CHANNEL}), got {item!r}")
        if name in result:
            raise ConfigError(f"channel map: interface {name!r} given twice")
        result[name] = int(number)
    _check_numbers(result)
    return result


def _check_numbers(mapping: Mapping[str, int]) -> None:
    seen: dict[int, str] = {}
    for name, number in mapping.items():
        if not 1 <= number <= MAX_CHANNEL:
            raise ConfigError(f"channel map: {name}={number}: expected 1..{MAX_CHANNEL}")
        if number in seen:
            raise ConfigError(f"channel map: {seen[number]} and {name} both map to {number}")
        seen[number] = name


def assign_channels(
    interfaces: tuple[str, ...], explicit: Mapping[str, int] | None = None
) -> dict[str, int]:
    """Tool channel number (1-based) of every interface in ``interfaces``.

    Interfaces named in ``explicit`` keep their number; the rest get the lowest free numbers
    from 1 in order of first appearance.  Frames without an interface (``""``) share the first
    channel of the log.
    """
    explicit = dict(explicit or {})
    _check_numbers(explicit)
    result: dict[str, int] = {}
    used = set(explicit.values())
    candidate = 1
    for name in interfaces:
        if name == _NO_INTERFACE:
            continue
        if name in explicit:
            result[name] = explicit[name]
            continue
        while candidate in used:
            candidate += 1
        if candidate > MAX_CHANNEL:
            raise ConfigError(f"more than {MAX_CHANNEL} interfaces in the log")
        result[name] = candidate
        used.add(candidate)
    if _NO_INTERFACE in interfaces:
        result[_NO_INTERFACE] = min(result.values(), default=1)
    return result
