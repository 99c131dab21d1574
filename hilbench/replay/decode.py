"""Turn a candump log of our DBC back into per-period records (no simulation re-run).

Works on the bench's own ``bus.log`` and on a log that ``candump -L`` recorded: only frames
matter, not who wrote the file.  Records are emitted in period order while the log streams
(memory stays bounded): period k is complete once the state of period k+2 has been seen, or at
the end of the log.  Within that window the frames of a period may come in any order: a
command or an SBW report logged before its period's state frames still lands in its period
(a log captured elsewhere need not hold one sender order: a kernel promises none for frames
sent from different CPUs, docs/bench.md).

The decoder judges every frame as the nodes do (:class:`~hilbench.bus.convert.StreamGuards`):
foreign frames (unknown IDs, wrong lengths), bad CRCs and implausible counters are counted and
ignored, so a log with fuzz or stray frames decodes to the clean run's records.  A last line
cut off mid-way (a killed recorder) is skipped and counted.  The fault account comes from the
log too: GW_Diag FaultCodes (injected, by kind) and the newest SBW_Fault (rejections, safe
reactions).
"""

from __future__ import annotations

import csv
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from hilbench.bus.codec import Codec
from hilbench.bus.convert import StateAssembler, StreamGuards
from hilbench.bus.log import read_candump_log
from hilbench.bus.messages import (
    BusMessage,
    GwDiag,
    SbwArrival,
    SbwFault,
    SbwStatus,
    SbwStatusEcho,
    SbwStatusMailbox,
    TargetAngle,
    VcuTargetAngle,
)
from hilbench.bus.wrap import unwrap, unwrap_s, unwrap_seq
from hilbench.delay.types import Command, LatchReport
from hilbench.errors import BusError
from hilbench.faults.kinds import GATEWAY_FAULT_KINDS, kind_of_code
from hilbench.sim.record import ControllerInfo, LatchInfo, StepRecord
from hilbench.vehicle.state import VehicleState

__all__ = ["BusStats", "LogDecoder", "read_vcu_csv"]


@dataclass
class BusStats:
    """Counts over the whole log."""

    frames: int = 0
    foreign: int = 0
    crc_errors: int = 0
    counter_errors: int = 0
    truncated_lines: int = 0
    by_name: Counter[str] = field(default_factory=Counter)
    injected: dict[str, int] = field(default_factory=lambda: dict.fromkeys(GATEWAY_FAULT_KINDS, 0))
    """Faults the gateway injected, by kind (from the GW_Diag FaultCodes)."""
    rejected_crc: int = 0
    """Target-angle frames the SBW rejected for a bad CRC (newest SBW_Fault, unwrapped)."""
    rejected_counter: int = 0
    safe_reactions: int = 0
    recovered_delays: dict[int, float] = field(default_factory=dict)
    """seq -> SBW arrival stamp minus VCU send stamp, as a VCU recovers it (bounded: last 4096)."""
    drawn_delays: dict[int, float] = field(default_factory=dict)
    """seq -> the delay the gateway announced in GW_Diag (bounded: last 4096)."""


@dataclass
class _Period:
    """What the log holds for one period, gathered in any arrival order (see ``records``)."""

    state: VehicleState | None = None
    cmd: Command | None = None
    latches: list[LatchInfo] = field(default_factory=list)


def read_vcu_csv(path: Path) -> Iterator[tuple[int, ControllerInfo]]:
    """(k, info) rows of the VCU's ``vcu.csv``."""
    with path.open(encoding="utf-8") as fh:
        for row in csv.DictReader(fh):
            yield (
                int(row["k"]),
                ControllerInfo(
                    np=int(row["np"]),
                    nc=int(row["nc"]),
                    delay_bound=int(row["delay_bound"]),
                    tau_est=float(row["tau_est"] or 0.0),
                    failed=row["failed"] == "1",
                    solve_s=float(row["solve_ms"]) * 1e-3,
                ),
            )


#: Messages the decoder judges by CRC and counter (the state frames: their assembler does).
_GUARDED = (
    VcuTargetAngle,
    GwDiag,
    SbwStatus,
    SbwStatusEcho,
    SbwStatusMailbox,
    SbwArrival,
    SbwFault,
)


class LogDecoder:
    """Streams ``StepRecord``s out of a candump log; ``stats`` fills in as it goes."""

    def __init__(self, ts: float, codec: Codec | None = None, history: int = 4096) -> None:
        self.ts = ts
        self.codec = codec if codec is not None else Codec()
        self.stats = BusStats()
        self._history = history
        self._states = StateAssembler()
        self._periods: dict[int, _Period] = {}
        self._sent: dict[int, Command] = {}
        self._drawn: dict[int, float] = {}
        self._status: dict[
            int, tuple[SbwStatus | None, SbwStatusEcho | None, SbwStatusMailbox | None]
        ] = {}
        self._seq_ref = 0
        self._t_ref = 0.0
        self._k_max = -1
        self._k_done = -1  # the newest period emitted
        self._guards = StreamGuards()

    def _k_of(self, t: float) -> int:
        return int(t / self.ts + 1e-6)

    def _bound(self, d: dict[int, float]) -> None:
        while len(d) > self._history:
            d.pop(next(iter(d)))

    def _on(self, msg: BusMessage) -> None:
        if isinstance(msg, _GUARDED) and not self._guards.judge(msg):
            return
        st = self._states.add(msg)
        if st is not None:
            k = round(st.t / self.ts)
            p = self._period(k)
            if p is not None:  # else a state of a period already emitted: too late
                p.state = st
            self._k_max = max(self._k_max, k)
            self._t_ref = st.t
            return
        if isinstance(msg, VcuTargetAngle):
            self._command(msg)
        elif isinstance(msg, SbwFault):
            bs = self.stats
            bs.rejected_crc = unwrap(msg.rejected_crc, bs.rejected_crc, 16)
            bs.rejected_counter = unwrap(msg.rejected_counter, bs.rejected_counter, 16)
            bs.safe_reactions = unwrap(msg.safe_reactions, bs.safe_reactions, 16)
        elif isinstance(msg, GwDiag):
            seq = unwrap_seq(msg.seq, self._seq_ref)
            kind = kind_of_code(msg.fault)
            if kind is not None:
                self.stats.injected[kind] += 1
            self._drawn[seq] = msg.delay_s
            self.stats.drawn_delays[seq] = msg.delay_s
            self._bound(self.stats.drawn_delays)
        elif isinstance(msg, SbwArrival):
            seq = unwrap_seq(msg.seq, self._seq_ref)
            sent = self._sent.get(seq)
            if sent is not None:
                self.stats.recovered_delays[seq] = unwrap_s(msg.arrived_s, sent.sent_s) - (
                    sent.sent_s
                )
                self._bound(self.stats.recovered_delays)
        elif isinstance(msg, SbwStatus | SbwStatusEcho | SbwStatusMailbox):
            self._status_part(msg)

    def _command(self, msg: TargetAngle) -> None:
        seq = unwrap_seq(msg.seq, self._seq_ref)
        self._seq_ref = seq
        cmd = Command(seq=seq, value=msg.angle, sent_s=unwrap_s(msg.sent_s, self._t_ref))
        self._sent[seq] = cmd
        while len(self._sent) > self._history:
            self._sent.pop(next(iter(self._sent)))
        p = self._period(self._k_of(cmd.sent_s))
        if p is not None and p.cmd is None:
            p.cmd = cmd

    def _status_part(self, msg: SbwStatus | SbwStatusEcho | SbwStatusMailbox) -> None:
        key = msg.alive if msg.alive is not None else -1
        s, e, m = self._status.get(key, (None, None, None))
        if isinstance(msg, SbwStatus):
            s = msg
        elif isinstance(msg, SbwStatusEcho):
            e = msg
        else:
            m = msg
        if s is None or e is None or m is None:
            self._status[key] = (s, e, m)
            return
        self._status.pop(key, None)
        latched = unwrap_s(s.latched_s, self._t_ref)
        if s.no_command:
            report = LatchReport(latched_s=latched, seq=None, sent_s=None, arrived_s=None)
            value = None
        else:
            seq = unwrap_seq(s.seq, self._seq_ref)
            report = LatchReport(
                latched_s=latched,
                seq=seq,
                sent_s=unwrap_s(e.sent_s, latched),
                arrived_s=unwrap_s(m.arrived_s, latched),
            )
            cmd = self._sent.get(seq)
            value = None if cmd is None else cmd.value
        p = self._period(self._k_of(latched))
        if p is not None:
            p.latches.append(
                LatchInfo(
                    report=report, fresh=s.fresh, applied_value=value, overwritten=m.overwritten
                )
            )

    def _period(self, k: int) -> _Period | None:
        """Period k's record in the making; None once it was emitted (or is too old)."""
        if k <= self._k_done:
            return None
        p = self._periods.get(k)
        if p is None:
            p = self._periods[k] = _Period()
        return p

    def _emit_until(self, k_last: int) -> Iterator[StepRecord]:
        for k in sorted(k for k in self._periods if k <= k_last):
            p = self._periods.pop(k)
            self._k_done = max(self._k_done, k)
            if p.state is None:  # a command or report without its state (a partial log)
                continue
            drawn = None if p.cmd is None else self._drawn.pop(p.cmd.seq, None)
            yield StepRecord(
                k=k, state=p.state, cmd=p.cmd, drawn_delay=drawn, latches=tuple(p.latches)
            )

    def _truncated(self, _line: str) -> None:
        self.stats.truncated_lines += 1

    def records(self, path: Path) -> Iterator[StepRecord]:
        """Every period's record, in order."""
        try:
            frames = read_candump_log(path, skip_truncated=True, on_truncated=self._truncated)
            for frame in frames:
                self.stats.frames += 1
                try:
                    msg = self.codec.decode(frame)
                except BusError:
                    msg = None
                if msg is None:
                    self.stats.foreign += 1
                    continue
                self.stats.by_name[msg.frame_name()] += 1
                e2e = getattr(msg, "e2e", None)
                if e2e is not None and not e2e.crc_ok:
                    self.stats.crc_errors += 1
                    continue
                self._on(msg)
                yield from self._emit_until(self._k_max - 2)
        except (OSError, ValueError) as exc:
            raise BusError(f"{path}: cannot read the candump log: {exc}") from exc
        finally:
            self.stats.counter_errors = (
                self._guards.rejected_counter + self._states.guards.rejected_counter
            )
        yield from self._emit_until(self._k_max)
