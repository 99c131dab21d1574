"""The recorder: writes every frame on the bus to ``bus.log`` in ``candump -L`` format.

In lockstep the log's timestamps are virtual (an epoch + simulated time), so two runs with one
seed give the same bytes: the time of a frame is the latest of: the sample time of the last
VEH_Stamp, the release time of a forwarded target angle (its send stamp + the delay its GW_Diag
announced), the latch time of an SBW_Status.  In realtime the frames' own receive stamps are
written.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import can

from hilbench.bus.log import CandumpLogWriter
from hilbench.bus.messages import ClockTick, GwDiag, SbwStatus, SbwTargetAngle, TickPhase, VehStamp
from hilbench.bus.wrap import unwrap_s
from hilbench.nodes.base import Node
from hilbench.scenario.model import Scenario

__all__ = ["Recorder"]


class Recorder(Node):
    def __init__(
        self,
        scenario: Scenario,
        bus: can.BusABC,
        *,
        path: Path,
        channel_name: str = "vcan0",
        **kw: Any,
    ) -> None:
        super().__init__(scenario, bus, **kw)
        lockstep = scenario.clock.mode == "lockstep"
        self.writer = CandumpLogWriter(
            path, channel_name, clock=(lambda: self._t) if lockstep else None
        )
        self._t = 0.0
        self._diag: dict[int, float] = {}
        self.frames = 0

    def _advance(self, msg: object) -> None:
        t = self._t
        if isinstance(msg, VehStamp):
            t = unwrap_s(msg.t_s, self._t)
        elif isinstance(msg, GwDiag):
            self._diag[msg.seq] = msg.delay_s
        elif isinstance(msg, SbwTargetAngle):
            t = unwrap_s(msg.sent_s, self._t) + self._diag.pop(msg.seq, 0.0)
        elif isinstance(msg, SbwStatus):
            t = unwrap_s(msg.latched_s, self._t)
        self._t = max(self._t, t)

    def run(self) -> None:
        self.ready()
        try:
            while not self.stop_event.is_set():
                rx = self.recv(0.1)
                if rx is None:
                    continue
                self._advance(rx.msg)
                self.writer.on_message_received(rx.frame)
                self.frames += 1
                if isinstance(rx.msg, ClockTick) and rx.msg.phase == TickPhase.STOP:
                    # frames sent after STOP by slower nodes are not part of the run
                    return
        finally:
            self.writer.stop()
