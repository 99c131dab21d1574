"""The timed bus's own log: every frame the medium carried, at its delivery time.

A lockstep bench on the timed bus (docs/network.md) has two records.  ``bus.log`` is the host
bus: the bench protocol's frames (the clock frames too, which no car's bus carries) at the
bench's virtual stamps.  ``network.log`` (this module) is the modelled bus: every frame the
medium delivered -- the bench's, at the lengths the medium gave them, and the restbus -- in
``candump -L`` format, stamped with the end of its EOF in bench time (the same epoch as
bus.log).  ``hilbench busload network.log`` measures what the run's ``network.load``
reports; the destroyed attempts and error frames of bit errors are not frames a candump
would log, so with errors the log's load is a little lower (docs/network.md).
"""

from __future__ import annotations

from pathlib import Path

import can

from hilbench.bus.log import VIRTUAL_EPOCH_S, CandumpLogWriter
from hilbench.network.types import WireFrame

__all__ = ["WireLog", "message_of"]


def message_of(frame: WireFrame) -> can.Message:
    """The host-bus (or log) message of a medium frame: its identifier, bytes and flags."""
    return can.Message(
        arbitration_id=frame.arbitration_id,
        is_extended_id=frame.is_extended,
        is_remote_frame=frame.is_remote,
        is_fd=frame.is_fd,
        bitrate_switch=frame.brs,
        data=frame.data,
        dlc=frame.dlc if frame.is_remote and frame.dlc is not None else None,
        check=False,
    )


class WireLog:
    """Writes :class:`WireFrame` deliveries to ``path`` (``candump -L``, channel ``channel``).

    Use it as the medium's tap (:attr:`~hilbench.network.medium.BusMedium.tap`); lines are
    flushed every ``flush_every`` frames and on :meth:`close`.
    """

    def __init__(self, path: Path, channel: str = "vcan0", *, flush_every: int = 256) -> None:
        self._t = 0.0
        self._writer = CandumpLogWriter(
            path, channel, clock=lambda: self._t, epoch_s=VIRTUAL_EPOCH_S, flush_every=flush_every
        )

    @property
    def frames(self) -> int:
        return self._writer.frames

    def __call__(self, frame: WireFrame, t_delivered: float) -> None:
        self._t = t_delivered
        self._writer.write(message_of(frame))

    def close(self) -> None:
        self._writer.close()
