"""The bench codec: typed messages <-> ``can.Message``, packed as cantools packs them.

One :class:`Codec` per node (it holds that node's transmit alive counters and receive counter
state; it is not meant to be shared between threads).  The database is loaded once per path
(``cantools.database.load_file(path, strict=True)``) and cached; it must hold every message of
the bench (a DBC missing one is refused with the names of the missing messages).

Encoding refuses any value outside its DBC range, NaN or infinite, with a :class:`BusError`
naming the message and the signal.  E2E frames get their alive counter and CRC filled in
(:mod:`hilbench.bus.e2e`); decoding reports the CRC and counter verdict in ``msg.e2e`` and
never drops a frame.  Timestamp and sequence wrap helpers live in :mod:`hilbench.bus.wrap`
and are re-exported here.

Speed (docs/bench-bus.md): what each message needs is derived once per DBC (``_Frame``,
``_Field``, ``_Check``); a frame is packed once, after the codec has applied cantools' strict
range rule itself, and its CRC byte is then filled in: by :mod:`hilbench.bus.packing` where it
covers the message (its bits as one int; cantools' conversions), else ``Message.encode(strict=
False)`` / ``Message.decode_simple``.  The bytes are those of a strict two-pass cantools encode
(tests/bus/test_codec_fastpath.py, tests/bus/test_packing.py)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import can
import cantools
from cantools.database.can import Database, Signal
from cantools.database.can import Message as DbcMessage
from cantools.database.errors import Error as CantoolsError
from cantools.database.errors import UnsupportedDatabaseFormatError

from hilbench.bus.e2e import COUNTER_MODULO, CounterTracker, crc8_sae_j1850
from hilbench.bus.messages import (
    BusMessage,
    ClockAck,
    ClockTick,
    E2EMessage,
    FieldKind,
    FieldSpec,
    GwDiag,
    Heartbeat,
    NodeId,
    SbwArrival,
    SbwFault,
    SbwStatus,
    SbwStatusEcho,
    SbwStatusMailbox,
    SbwTargetAngle,
    VcuTargetAngle,
    VehHeading,
    VehLateral,
    VehPosition,
    VehStamp,
    VehSteering,
    VehVelocity,
)
from hilbench.bus.packing import Packer, packer_for
from hilbench.bus.wrap import s_to_wire_us, unwrap_s, unwrap_seq, unwrap_us, wrap_seq
from hilbench.errors import BusError, InputError
from hilbench.limits import DBC_MB, open_input
from hilbench.resources import DEFAULT_DBC

__all__ = [
    "DEFAULT_DBC",
    "FORWARDS",
    "Codec",
    "load_database",
    "unwrap_s",
    "unwrap_seq",
    "unwrap_us",
    "wrap_seq",
]


#: Gateway forwards: source frame -> forwarded frame (payload bytes identical).
FORWARDS: dict[str, str] = {"VCU_TargetAngle": "SBW_TargetAngle"}

_CRC = "CRC"
_ALIVE = "AliveCounter"
_FD_LENGTHS = (0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64)

# frame name -> (message class, fields fixed by the frame rather than carried as signals)
_CLASSES: dict[str, tuple[type[BusMessage], dict[str, Any]]] = {
    "CLK_Tick": (ClockTick, {}),
    **{f"CLK_Ack_{n.name}": (ClockAck, {}) for n in NodeId},
    "VCU_TargetAngle": (VcuTargetAngle, {}),
    "SBW_TargetAngle": (SbwTargetAngle, {}),
    "SBW_Status": (SbwStatus, {}),
    "SBW_StatusEcho": (SbwStatusEcho, {}),
    "SBW_StatusMailbox": (SbwStatusMailbox, {}),
    "SBW_Arrival": (SbwArrival, {}),
    "SBW_Fault": (SbwFault, {}),
    "VEH_Stamp": (VehStamp, {}),
    "VEH_Position": (VehPosition, {}),
    "VEH_Heading": (VehHeading, {}),
    "VEH_Velocity": (VehVelocity, {}),
    "VEH_Lateral": (VehLateral, {}),
    "VEH_Steering": (VehSteering, {}),
    "GW_Diag": (GwDiag, {}),
    **{f"HB_{n.name}": (Heartbeat, {"node": n}) for n in NodeId},
}


@dataclass(frozen=True, slots=True)
class _Field:
    """One message field, with what its signal's checks need, derived once per DBC."""

    attr: str
    signal: str
    kind: FieldKind
    enum: type[Any] | None
    modulo: int  # WRAP: 2^(signal length)
    maximum: int | None  # SAT: the signal maximum
    lo: float | None  # range check of PHYS / DURATION / ENUM (the DBC minimum / maximum)
    hi: float | None
    unit: str
    convert: Callable[[Any], Any]  # decode: signal value -> field value


@dataclass(frozen=True, slots=True)
class _Check:
    """cantools' ``strict=True`` range rule for one signal (scaled value within
    ``[minimum - |scale| 1e-6, maximum + |scale| 1e-6]``, unless its raw value is one of the
    signal's choices), applied by the codec itself so that cantools can pack with
    ``strict=False``."""

    signal: str
    lo: float | None
    hi: float | None
    conversion: Any  # the signal's conversion if it has choices, else None
    minimum: float | None
    maximum: float | None


@dataclass(frozen=True, slots=True)
class _Frame:
    """Everything the codec needs about one DBC message, derived once."""

    name: str
    message: DbcMessage
    cls: type[BusMessage]
    fixed: dict[str, Any]
    brs: bool
    data_id: int | None  # None: not E2E-protected
    crc_byte: int
    crc_init: int  # CRC register after the data id bytes (crc8_sae_j1850 chaining)
    fields: tuple[_Field, ...]
    checks: tuple[_Check, ...]
    fast: bool  # the fields (+ E2E signals) are exactly the message's signals: own checks
    packer: Packer | None  # fast frames whose bits bus/packing.py packs (cantools' equal)


def _attr(message: DbcMessage, name: str) -> Any:
    attrs = message.dbc.attributes if message.dbc is not None else {}
    return attrs[name].value if name in attrs else None


def _field(spec: FieldSpec, sig: Signal) -> _Field:
    return _Field(
        attr=spec.attr,
        signal=spec.signal,
        kind=spec.kind,
        enum=spec.enum,
        modulo=1 << sig.length,
        maximum=None if sig.maximum is None else int(sig.maximum),
        lo=sig.minimum,
        hi=sig.maximum,
        unit=f" {sig.unit}" if sig.unit else "",
        convert=_converter(spec),
    )


def _check(sig: Signal) -> _Check:
    tol = abs(sig.conversion.scale) * 1e-6
    return _Check(
        signal=sig.name,
        lo=None if sig.minimum is None else sig.minimum - tol,
        hi=None if sig.maximum is None else sig.maximum + tol,
        conversion=sig.conversion if sig.conversion.choices else None,
        minimum=sig.minimum,
        maximum=sig.maximum,
    )


def _check_layout(path: str, message: DbcMessage) -> _Frame:
    name = message.name
    if name not in _CLASSES:
        raise BusError(f"{path}: message {name} has no message class in hilbench.bus.messages")
    cls, fixed = _CLASSES[name]
    signals = {s.name: s for s in message.signals}
    for spec in cls.FIELDS:
        if spec.signal not in signals:
            raise BusError(f"{path}: {name} lacks signal {spec.signal} (field {spec.attr})")
    if message.is_fd and message.length not in _FD_LENGTHS:
        raise BusError(f"{path}: {name}: {message.length} bytes is not a CAN FD length")
    data_id = None
    crc_byte = -1
    used = {spec.signal for spec in cls.FIELDS}
    if issubclass(cls, E2EMessage):
        crc, alive = signals.get(_CRC), signals.get(_ALIVE)
        if crc is None or alive is None:
            raise BusError(f"{path}: E2E message {name} needs signals {_CRC} and {_ALIVE}")
        if crc.length != 8 or crc.start % 8 or crc.byte_order != "little_endian":
            raise BusError(f"{path}: {name}.{_CRC} must be one whole byte")
        if alive.length != 4:
            raise BusError(f"{path}: {name}.{_ALIVE} must be 4 bits")
        data_id = _attr(message, "E2EDataId")
        if data_id is None:
            raise BusError(f"{path}: E2E message {name} has no E2EDataId attribute")
        crc_byte = crc.start // 8
        used |= {_CRC, _ALIVE}
    did = 0 if data_id is None else int(data_id)
    fast = used == set(signals) and not message.is_container and not message.is_multiplexed()
    return _Frame(
        name=name,
        message=message,
        cls=cls,
        fixed=fixed,
        brs=bool(message.is_fd and int(_attr(message, "CANFD_BRS") or 0)),
        data_id=None if data_id is None else did,
        crc_byte=crc_byte,
        crc_init=crc8_sae_j1850((did & 0xFF, (did >> 8) & 0xFF)) ^ 0xFF,
        fields=tuple(_field(spec, signals[spec.signal]) for spec in cls.FIELDS),
        checks=tuple(_check(s) for s in message.signals),
        fast=fast,
        packer=packer_for(message) if fast else None,
    )


@lru_cache(maxsize=8)
def _load(path: str) -> tuple[Database, dict[str, _Frame]]:
    try:  # a regular file, bounded: no FIFO hang, no 2 GB parse
        open_input(Path(path), "DBC file", DBC_MB).close()
    except InputError as exc:
        raise BusError(f"cannot load the DBC: {exc}") from None
    try:
        db = cantools.database.load_file(path, strict=True)
    except (OSError, UnsupportedDatabaseFormatError, CantoolsError, ValueError, KeyError) as exc:
        why = " ".join(str(exc).split()) or type(exc).__name__
        raise BusError(f"{path}: cannot load the DBC: {why}") from exc
    if not isinstance(db, Database):
        raise BusError(f"{path}: not a CAN database")
    frames = {m.name: _check_layout(path, m) for m in db.messages}
    missing = [name for name in _CLASSES if name not in frames]
    if missing:
        raise BusError(f"{path}: the DBC lacks message(s) the bench needs: {', '.join(missing)}")
    return db, frames


def load_database(path: str | Path = DEFAULT_DBC) -> Database:
    """The cantools database of ``path`` (strict load, layout checked, cached per path)."""
    return _load(str(Path(path).resolve()))[0]


def _fail(frame: str, signal: str, why: str) -> BusError:
    return BusError(f"{frame}.{signal}: {why}")


class Codec:
    """Encode/decode bench messages with the DBC (default ``dbc/hilbench.dbc``).

    ``max_counter_delta`` is the receive tolerance of the alive-counter check (1: every frame
    must advance the counter by exactly one).
    """

    def __init__(self, dbc_path: str | Path = DEFAULT_DBC, *, max_counter_delta: int = 1) -> None:
        self._db, self._by_name = _load(str(Path(dbc_path).resolve()))
        self._by_id = {
            (f.message.frame_id, f.message.is_extended_frame): f for f in self._by_name.values()
        }
        self._tx_alive: dict[str, int] = {}
        self._rx = CounterTracker(max_counter_delta)

    @property
    def database(self) -> Database:
        """The underlying (shared, read-only) cantools database."""
        return self._db

    def frame_id(self, name: str) -> int:
        """Arbitration id of DBC message ``name``."""
        return self._frame(name).message.frame_id

    def layout(self, name: str) -> tuple[int, int]:
        """(data bytes, CRC byte index) of E2E message ``name`` (BusError if not E2E)."""
        f = self._frame(name)
        if f.data_id is None:
            raise BusError(f"{name} is not E2E-protected")
        return f.message.length, f.crc_byte

    def frame_name(self, frame_id: int, is_extended: bool = False) -> str | None:
        """DBC message name of an arbitration id, or None if it is not ours."""
        f = self._by_id.get((frame_id, is_extended))
        return None if f is None else f.name

    def classify(self, frame: can.Message) -> str | None:
        """What :meth:`decode` would make of ``frame``, without unpacking it: its DBC message
        name, None for an ID (or error/remote frame) not ours; :class:`BusError` for a frame of
        ours with the wrong length.  (A node that needs only some of its frames decoded.)"""
        if frame.is_error_frame or frame.is_remote_frame:
            return None
        f = self._by_id.get((frame.arbitration_id, frame.is_extended_id))
        if f is None:
            return None
        if len(frame.data) != f.message.length:
            raise BusError(
                f"{f.name}: expected {f.message.length} data bytes, got {len(frame.data)}"
            )
        return f.name

    def reset_counters(self) -> None:
        """Restart every transmit alive counter at 0 and forget the receive counters."""
        self._tx_alive.clear()
        self._rx.reset()

    # --- encode -----------------------------------------------------------------------------

    def encode(self, msg: BusMessage, *, timestamp: float = 0.0) -> can.Message:
        """``msg`` as a ``can.Message`` (CRC and, unless ``msg.alive`` is set, counter filled).

        Raises :class:`BusError` naming message and signal for a value out of the DBC range,
        NaN, infinite or of the wrong type (cantools' strict rule, :class:`_Check`).  Packed
        once: the CRC signal is one whole byte (checked when the DBC is loaded), so the CRC
        over the frame packed with CRC 0 goes into that byte, as a second pack would put it."""
        name = msg.frame_name()
        frame = self._frame(name)
        if not isinstance(msg, frame.cls):
            raise BusError(f"{name}: expected a {frame.cls.__name__}, got {type(msg).__name__}")
        values = {f.signal: _to_wire(name, f, getattr(msg, f.attr)) for f in frame.fields}
        if frame.data_id is not None and isinstance(msg, E2EMessage):
            alive = msg.alive if msg.alive is not None else self._tx_alive.get(name, 0)
            if isinstance(alive, bool) or not isinstance(alive, int) or not 0 <= alive < 16:
                raise _fail(name, _ALIVE, f"expected an int in 0..15, got {alive!r}")
            values[_ALIVE] = alive
            values[_CRC] = 0
            buf = bytearray(_pack(frame, values))
            b = frame.crc_byte
            buf[b] = crc8_sae_j1850(buf[:b] + buf[b + 1 :], init=frame.crc_init)
            data = bytes(buf)
            self._tx_alive[name] = (alive + 1) % COUNTER_MODULO
        else:
            data = _pack(frame, values)
        m = frame.message
        return can.Message(
            timestamp=timestamp,
            arbitration_id=m.frame_id,
            is_extended_id=m.is_extended_frame,
            is_fd=m.is_fd,
            bitrate_switch=frame.brs,
            dlc=len(data),
            data=data,
        )

    def forward(self, frame: can.Message, *, timestamp: float | None = None) -> can.Message:
        """The gateway's forward of ``frame``: same payload bytes under the forward's ID.

        Only the frames in :data:`FORWARDS` (VCU_TargetAngle -> SBW_TargetAngle) forward; the
        E2E data id of both is the same, so the CRC stays valid.
        """
        source = self.frame_name(frame.arbitration_id, frame.is_extended_id)
        if source not in FORWARDS or frame.is_remote_frame or frame.is_error_frame:
            raise BusError(
                f"frame 0x{frame.arbitration_id:X} ({source}) is not a forwardable "
                f"frame; forwardable: {', '.join(FORWARDS)}"
            )
        target = self._frame(FORWARDS[source]).message
        return can.Message(
            timestamp=frame.timestamp if timestamp is None else timestamp,
            arbitration_id=target.frame_id,
            is_extended_id=target.is_extended_frame,
            is_fd=frame.is_fd,
            bitrate_switch=frame.bitrate_switch,
            dlc=frame.dlc,
            data=bytes(frame.data),
        )

    # --- decode -----------------------------------------------------------------------------

    def decode(self, frame: can.Message) -> BusMessage | None:
        """The typed message of ``frame``, or None for an ID (or error/remote frame) not ours.

        E2E messages carry ``alive`` and ``e2e`` (CRC and counter verdict); a frame with a bad
        CRC is still returned.  A frame of ours with the wrong length raises :class:`BusError`.
        """
        if frame.is_error_frame or frame.is_remote_frame:
            return None
        f = self._by_id.get((frame.arbitration_id, frame.is_extended_id))
        if f is None:
            return None
        data = bytes(frame.data)
        if len(data) != f.message.length:
            raise BusError(f"{f.name}: expected {f.message.length} data bytes, got {len(data)}")
        try:
            if f.packer is not None:
                values = f.packer.unpack(data)
            else:
                values = f.message.decode_simple(data, decode_choices=False, scaling=True)
        except (cantools.database.DecodeError, ValueError) as exc:
            raise BusError(f"{f.name}: cannot decode {data.hex().upper()}: {exc}") from exc
        kwargs: dict[str, Any] = {fld.attr: fld.convert(values[fld.signal]) for fld in f.fields}
        if f.fixed:
            kwargs.update(f.fixed)
        if f.data_id is not None:
            b = f.crc_byte
            alive = int(values[_ALIVE])  # unscaled ints
            crc_ok = crc8_sae_j1850(data[:b] + data[b + 1 :], init=f.crc_init) == values[_CRC]
            kwargs["alive"] = alive
            kwargs["e2e"] = self._rx.check(f.name, alive, crc_ok)
        return f.cls(**kwargs)

    # --- internals --------------------------------------------------------------------------

    def _frame(self, name: str) -> _Frame:
        try:
            return self._by_name[name]
        except KeyError:
            raise BusError(f"no message {name!r} in the DBC") from None


def _pack(frame: _Frame, values: dict[str, int | float]) -> bytes:
    """cantools packs ``values``; with ``frame.fast`` after the strict range rule here."""
    strict = not frame.fast
    if frame.fast:
        for chk in frame.checks:
            v = values[chk.signal]
            conv = chk.conversion
            if conv is not None and conv.numeric_scaled_to_raw(v) in conv.choices:
                continue
            if (chk.lo is not None and v < chk.lo) or (chk.hi is not None and v > chk.hi):
                raise BusError(
                    f"{frame.name}: cannot encode: signal {chk.signal} value {v!r} outside "
                    f"[{chk.minimum}, {chk.maximum}]"
                )
    if frame.packer is not None:
        data = frame.packer.pack(values)
        if data is not None:
            return data
    try:
        return bytes(frame.message.encode(values, scaling=True, padding=False, strict=strict))
    except (cantools.database.EncodeError, ValueError, KeyError, OverflowError) as exc:
        raise BusError(f"{frame.name}: cannot encode: {exc}") from exc


def _to_wire(name: str, f: _Field, value: Any) -> int | float:
    """The value cantools packs for field ``f`` (checked: type, finite, DBC range)."""
    kind = f.kind
    if kind is FieldKind.BOOL:
        if not isinstance(value, bool):
            raise _fail(name, f.signal, f"expected a bool, got {value!r}")
        return int(value)
    if kind is FieldKind.STAMP:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise _fail(name, f.signal, f"expected seconds, got {value!r}")
        if not math.isfinite(value):
            raise _fail(name, f.signal, f"timestamp is not finite: {value!r}")
        return s_to_wire_us(value)
    if kind is FieldKind.WRAP or kind is FieldKind.SAT or kind is FieldKind.ENUM:
        if isinstance(value, bool) or not isinstance(value, int):
            raise _fail(name, f.signal, f"expected an int, got {value!r}")
        if value < 0:
            raise _fail(name, f.signal, f"must be >= 0, got {value}")
        if kind is FieldKind.WRAP:
            return value % f.modulo
        if kind is FieldKind.SAT:
            return value if f.maximum is None else min(value, f.maximum)
        raw: int | float = int(value)
    else:  # PHYS, DURATION
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise _fail(name, f.signal, f"expected a number, got {value!r}")
        if not math.isfinite(value):
            raise _fail(name, f.signal, f"value is not finite: {value!r}")
        raw = round(value * 1e6) if kind is FieldKind.DURATION else float(value)
    lo, hi = f.lo, f.hi
    if (lo is not None and raw < lo) or (hi is not None and raw > hi):
        raise _fail(name, f.signal, f"value {raw!r}{f.unit} out of range [{lo}, {hi}]{f.unit}")
    return raw


def _us_to_s(value: Any) -> float:
    return int(value) * 1e-6


def _converter(spec: FieldSpec) -> Callable[[Any], Any]:
    """Decoded (scaled) signal value -> the message field's Python value."""
    kind = spec.kind
    if kind is FieldKind.PHYS:
        return float
    if kind is FieldKind.STAMP or kind is FieldKind.DURATION:
        return _us_to_s
    if kind is FieldKind.BOOL:
        return bool
    enum = spec.enum
    if kind is FieldKind.ENUM and enum is not None:
        return lambda value: enum(int(value))
    return int
