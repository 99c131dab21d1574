"""What the bench knows about an external VCU: its answers, read back from bus.log.

An external VCU (``bus.external: [vcu]``, docs/can.md "External VCU") keeps no account the
bench could read, so its account comes from the log, the same way in both clock modes:
period k's sample is the VEH_Stamp frame of t_k (good CRC); it is **answered** when a
VCU_TargetAngle frame (good CRC) is logged at most Ts x dilation after it -- the deadline the
built-in VCU holds itself to (it counts a miss when its command leaves later than one period
after the sample was due) -- and **missed** otherwise.  In lockstep the log's stamps are
virtual time, so a VCU that answers every tick misses none.
"""

from __future__ import annotations

from collections import deque
from pathlib import Path

from hilbench.bus.codec import Codec
from hilbench.bus.log import read_candump_log
from hilbench.bus.messages import VcuTargetAngle, VehStamp
from hilbench.errors import BusError
from hilbench.metrics.sketch import QuantileSketch
from hilbench.scenario.model import Scenario

__all__ = ["FIRST_MISSES", "ExternalAccount", "external_report"]

FIRST_MISSES = 20
"""Missed periods listed with their time in metrics.json (the count is never capped)."""


class ExternalAccount:
    """Pure: feed the log's samples and commands in log order (:meth:`sample`,
    :meth:`command`); :meth:`report` is the ``external_vcu`` block."""

    def __init__(self, budget_s: float) -> None:
        self.budget_s = budget_s
        self.samples = 0
        self.commands = 0
        self.answered = 0
        self.first_misses: list[dict[str, float | None]] = []
        self.latency = QuantileSketch(1e-2, max_bins=2048)
        self._open: deque[tuple[float, float]] = deque()  # (log stamp, sample t) unanswered

    def _expire(self, now: float) -> None:
        while self._open and now - self._open[0][0] > self.budget_s:
            _stamp, t_s = self._open.popleft()
            self._miss(t_s, None)

    def _miss(self, t_s: float, late_s: float | None) -> None:
        if len(self.first_misses) < FIRST_MISSES:
            late = None if late_s is None else round(late_s * 1e3, 3)
            self.first_misses.append({"t_s": round(t_s, 6), "late_ms": late})

    def sample(self, stamp: float, t_s: float) -> None:
        self._expire(stamp)
        self.samples += 1
        self._open.append((stamp, t_s))

    def command(self, stamp: float) -> None:
        self.commands += 1
        self._expire(stamp)
        if self._open:  # one command answers every sample still open (a VCU that skipped one
            first = self._open[0][0]  # computes from the newest)
            self.latency.add(max(stamp - first, 0.0))
            self.answered += len(self._open)
            self._open.clear()

    def report(self) -> dict[str, object]:
        left = list(self._open)  # the log ended less than a budget after these samples
        for _stamp, t_s in left:
            self._miss(t_s, None)
        sk = self.latency
        return {
            "samples": self.samples,
            "commands": self.commands,
            "answered": self.answered,
            "missed": self.samples - self.answered,
            "budget_ms": round(self.budget_s * 1e3, 6),
            "latency_ms": {
                "p50": 1e3 * (sk.quantile(0.5) or 0.0),
                "p99": 1e3 * (sk.quantile(0.99) or 0.0),
                "max": 1e3 * (sk.max or 0.0),
                "n": sk.count,
            },
            "first_misses": self.first_misses,
        }


def external_report(log: Path, scn: Scenario, *, codec: Codec | None = None) -> dict[str, object]:
    """The ``external_vcu`` block of metrics.json from ``log`` (see the module docstring).

    ``latency_ms`` is log time from a sample to the first command after it (wall ms in
    realtime, virtual ms -- 0 -- in lockstep).
    """
    codec = codec if codec is not None else Codec()
    factor = scn.clock.factor if scn.clock.mode == "realtime" else 1.0
    acc = ExternalAccount(scn.ts_s * factor)
    ids = {codec.frame_id("VEH_Stamp"): VehStamp, codec.frame_id("VCU_TargetAngle"): None}
    mode = {"mode": scn.clock.mode, "nodes": list(scn.bus.external)}
    if not log.exists():
        return {**mode, **acc.report()}
    for frame in read_candump_log(log, skip_truncated=True):
        if frame.arbitration_id not in ids or frame.is_extended_id:
            continue
        try:
            msg = codec.decode(frame)
        except BusError:
            continue
        e2e = getattr(msg, "e2e", None)
        if e2e is not None and not e2e.crc_ok:
            continue
        if isinstance(msg, VehStamp):
            acc.sample(frame.timestamp, msg.t_s)
        elif isinstance(msg, VcuTargetAngle):
            acc.command(frame.timestamp)
    return {**mode, **acc.report()}
