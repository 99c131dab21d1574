"""``kind: dbc``: every message of a DBC with a cycle time, sent from its transmitter
(docs/network.md, "Restbus").

* a message takes part when its ``GenMsgCycleTime`` (cantools' ``cycle_time``) is > 0 ms;
  others (event messages, cycle 0) are left out; a DBC with none is refused;
* its sender is its first transmitter (``BO_ ... NODE``), as ``restbus[i].NODE``: one transmit
  queue per transmitter node, as on a real ECU with one CAN controller; a message with no
  transmitter (``Vector__XXX``) gets ``restbus[i].Vector__XXX``;
* its payload is the DBC's initial values (``GenSigStartValue``, cantools' ``raw_initial``; 0
  where none is given), encoded once by cantools, unscaled, padded with zero bits;
* a CAN FD message (``VFrameFormat`` ``*_FD``) is sent with BRS (the DBC has no flag for it;
  the bench's own FD frames use BRS);
* its phase is drawn per seed, uniform in [0, cycle).
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from hilbench.errors import InputError, ScenarioError
from hilbench.limits import DBC_MB, read_text_input
from hilbench.network.periodic import PeriodicMessage, PeriodicSource
from hilbench.network.types import WireFrame

__all__ = ["load_dbc", "read_dbc_source"]


def _error(path: Path, field: str, expected: str) -> ScenarioError:
    return ScenarioError(str(path), field, expected)


#: Databases parsed in this process, by the sha-256 of their text (newest last): a timed
#: ``hilbench sim`` resolves the bench's DBC twice (the check, then the run) and a sweep
#: worker once per run; cantools takes ~20 ms to parse it, more than a short run's bus.
_PARSED: OrderedDict[bytes, Any] = OrderedDict()
_PARSED_MAX = 8


def load_dbc(path: Path, field: str) -> Any:
    """The cantools database of ``path`` (bounded read, lenient), or a ScenarioError naming
    the file and ``field``.  The same text gives the same database object (shared: read it,
    never change it)."""
    import cantools

    try:
        text = read_text_input(path, "DBC file", DBC_MB)
    except InputError as exc:
        raise _error(path, field, str(exc).removeprefix(f"{path}: ")) from None
    key = hashlib.sha256(text.encode("utf-8", "surrogatepass")).digest()
    db = _PARSED.get(key)
    if db is not None:
        _PARSED.move_to_end(key)
        return db
    try:
        db = cantools.database.load_string(text, database_format="dbc", strict=False)
    except Exception as exc:  # cantools raises a dozen types for junk; all mean "not a DBC"
        why = " ".join(str(exc).split())[:200]
        raise _error(path, field, f"expected a DBC file, got {why or type(exc).__name__}") from None
    _PARSED[key] = db
    while len(_PARSED) > _PARSED_MAX:
        _PARSED.popitem(last=False)
    return db


def _payload(msg: Any, path: Path, field: str) -> bytes:
    values = {s.name: (s.raw_initial if s.raw_initial is not None else 0) for s in msg.signals}
    try:
        return bytes(msg.encode(values, scaling=False, padding=False, strict=False))
    except Exception as exc:  # cantools' EncodeError and friends: the DBC's own inconsistency
        why = " ".join(str(exc).split())[:160]
        raise _error(
            path, field, f"expected message {msg.name} to encode its initial values, got {why}"
        ) from None


def read_dbc_source(
    path: Path,
    field: str,
    index: int,
    rng: np.random.Generator,
    seconds: Callable[[WireFrame], float],
) -> PeriodicSource:
    """The restbus source of DBC ``path`` (item ``index``; ``field`` names it in errors).

    ``seconds(frame)`` is the frame's time on the wire at the bus's bit rates (for ``load``).
    """
    db = load_dbc(path, field)
    cyclic = [m for m in db.messages if (m.cycle_time or 0) > 0]
    if not cyclic:
        raise _error(
            path,
            field,
            f"expected messages with a GenMsgCycleTime > 0, got none of {len(db.messages)} "
            "messages",
        )
    phases = rng.uniform(0.0, 1.0, size=len(cyclic))
    out: list[PeriodicMessage] = []
    load = 0.0
    for m, u in zip(cyclic, phases, strict=True):
        node = m.senders[0] if m.senders else "Vector__XXX"
        frame = WireFrame(
            t_queued=0.0,
            sender=f"restbus[{index}].{node}",
            arbitration_id=int(m.frame_id),
            data=_payload(m, path, field),
            is_extended=bool(m.is_extended_frame),
            is_fd=bool(m.is_fd),
            brs=bool(m.is_fd),
        )
        period = float(m.cycle_time) / 1000.0
        out.append(PeriodicMessage(frame, period, float(u) * period))
        try:
            load += seconds(frame) / period
        except ValueError as exc:
            raise _error(
                path, field, f"expected message {m.name} to be a CAN frame: {exc}"
            ) from None
    return PeriodicSource(f"restbus[{index}] dbc {path.name}", out, load)
