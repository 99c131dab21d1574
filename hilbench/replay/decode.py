"""Turn a candump log of our DBC back into per-period records (no simulation re-run).

Works on the bench's own ``bus.log`` and on a log that ``candump -L`` recorded: only frames
matter, not who wrote the file.  Records are emitted in period order while the log streams
(memory stays bounded): period k is complete once the state of period k+2 has been seen, or at
the end of the log.  Within that window the frames of a period may come in any order: a
command or an SBW report logged before its period's state frames still lands in its period
(a log captured elsewhere need not hold one sender order: a kernel promises none for frames
sent from different CPUs, docs/bench.md).

The decoder judges every frame as the nodes do (:class:`~hilbench.bus.domain.StreamGuards`):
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
from hilbench.bus.domain import LatchAssembler, StateAssembler, StreamGuards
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
from hilbench.core.record import ControllerInfo, LatchInfo, StepRecord
from hilbench.delay.types import Command
from hilbench.errors import BusError, InputError
from hilbench.faults.kinds import GATEWAY_FAULT_KINDS, kind_of_code
from hilbench.vehicle.state import VehicleState

__all__ = [
    "BusStats",
    "LogDecoder",
    "check_decoded",
    "check_e2e_share",
    "read_vcu_csv",
    "read_vcu_csv_checked",
]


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
    states: int = 0
    """Complete vehicle-state samples assembled (one per period in a clean log)."""
    states_off_grid: int = 0
    """States whose time is not a multiple of Ts (by more than 5 % of Ts): Ts mismatch."""
    states_same_period: int = 0
    """States that fall in the period of the previous one: the log's Ts is shorter."""
    states_backwards: int = 0
    """States older than the previous one (a log in reverse order, or two runs in one)."""
    states_skipping: int = 0
    """States more than one period after the previous one: the log's Ts is longer."""
    state_step_s: float | None = None
    """The time between the first two states (the log's own Ts in a clean log)."""
    stamps_backwards: int = 0
    """Lines whose stamp is older than the previous line's."""
    periods: int = 0
    """Period records emitted (a state and whatever came with it)."""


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
            yield _vcu_row(row)


def check_e2e_share(log: Path, failed: int, ours: int) -> None:
    """Refuse (InputError) a log in which most of the bench's ``ours`` frames fail their CRC or
    alive-counter check (``failed``): frames out of their order, e.g. a reversed log."""
    if 2 * failed > ours:
        raise InputError(
            f"{log}: {failed} of {ours} frames of the bench fail their CRC or alive-counter "
            "check; expected one run's log in its order"
        )


def check_decoded(stats: BusStats, log: Path, ts: float) -> None:
    """Refuse (InputError) a decoded log that is not one run of this bench at period ``ts``:
    no decodable period, states that go back in time, or states that do not sit one per
    period on the Ts grid (the scenario's Ts is not the log's)."""
    if stats.periods == 0:
        raise InputError(
            f"{log}: no decodable period in {stats.frames} frames ({stats.foreign} foreign, "
            f"{stats.crc_errors} bad CRC, {stats.counter_errors} implausible counter); "
            "expected a candump log of a hilbench run"
        )
    ours = stats.frames - stats.foreign
    if 2 * stats.stamps_backwards > stats.frames:
        raise InputError(
            f"{log}: the stamps go back in time at {stats.stamps_backwards} of {stats.frames} "
            "lines; expected a log in time order (not reversed)"
        )
    check_e2e_share(log, stats.crc_errors + stats.counter_errors, ours)
    if stats.states_backwards:
        raise InputError(
            f"{log}: the vehicle state goes back in time at {stats.states_backwards} of "
            f"{stats.states} samples; expected one run in time order (not reversed or merged)"
        )
    n = max(1, stats.states - 1)
    wrong = max(stats.states_off_grid, stats.states_same_period, stats.states_skipping)
    if 2 * wrong > n:
        step = stats.state_step_s
        seen = "" if step is None else f"; the log's states are {step:.6g} s apart"
        raise InputError(
            f"{log}: the log does not match the scenario's ts_s = {ts:g} s{seen}; "
            "give the run's own scenario (--scenario)"
        )


def read_vcu_csv_checked(path: Path) -> int:
    """Check a ``vcu.csv`` the user gave (bounded, streamed, every row parsed); the number of
    rows.  A junk file is an InputError naming the line."""
    import io

    from hilbench.limits import LOG_MB, open_input

    rows = 0
    with io.TextIOWrapper(open_input(path, "VCU account (vcu.csv)", LOG_MB), "utf-8") as fh:
        reader = csv.DictReader(fh)
        try:
            names = reader.fieldnames or []
            missing = [c for c in _VCU_COLUMNS if c not in names]
            if missing:
                raise InputError(
                    f"{path}: expected a vcu.csv with columns {', '.join(_VCU_COLUMNS)}; "
                    f"missing {', '.join(missing)}"
                )
            for row in reader:
                _vcu_row(row)
                rows += 1
        except (KeyError, TypeError, ValueError, csv.Error) as exc:
            raise InputError(
                f"{path}: line {reader.line_num}: expected a vcu.csv row, got {exc}"
            ) from None
    return rows


_VCU_COLUMNS = ("k", "np", "nc", "delay_bound", "tau_est", "failed", "solve_ms")


def _vcu_row(row: dict[str, str]) -> tuple[int, ControllerInfo]:
    return (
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
        self._latch_parts = LatchAssembler()
        self._seq_ref = 0
        self._t_ref = 0.0
        self._k_max = -1
        self._k_done = -1  # the newest period emitted
        self._guards = StreamGuards()
        self._state_t: float | None = None
        self._state_k = -1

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
            x = st.t / self.ts
            k = round(x)
            self._judge_state(st.t, k, x)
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

    def _judge_state(self, t: float, k: int, x: float) -> None:
        bs = self.stats
        bs.states += 1
        if abs(x - k) > 0.05:
            bs.states_off_grid += 1
        if self._state_t is not None:
            if bs.state_step_s is None:
                bs.state_step_s = t - self._state_t
            if t < self._state_t:
                bs.states_backwards += 1
            elif k == self._state_k:
                bs.states_same_period += 1
            elif k > self._state_k + 1:
                bs.states_skipping += 1
        self._state_t, self._state_k = t, k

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
        parts = self._latch_parts.add(msg)
        if parts is None:
            return
        report = parts.report(self._t_ref, self._seq_ref)
        cmd = None if report.seq is None else self._sent.get(report.seq)
        p = self._period(self._k_of(report.latched_s))
        if p is not None:
            p.latches.append(
                LatchInfo(
                    report=report,
                    fresh=parts.status.fresh,
                    applied_value=None if cmd is None else cmd.value,
                    overwritten=parts.mailbox.overwritten,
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
            self.stats.periods += 1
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
            last_stamp = float("-inf")
            for frame in frames:
                self.stats.frames += 1
                if frame.timestamp < last_stamp:
                    self.stats.stamps_backwards += 1
                last_stamp = frame.timestamp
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
            raise InputError(f"{path}: cannot read the candump log: {exc}") from exc
        finally:
            self.stats.counter_errors = (
                self._guards.rejected_counter + self._states.guards.rejected_counter
            )
        yield from self._emit_until(self._k_max)
