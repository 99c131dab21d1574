"""One period's record, and the recorder that turns records into trace.csv and metrics.

The in-process simulation and the bench's log decoder both produce ``StepRecord``s and feed
the same ``RunRecorder``, so a bench run and a simulation are measured by one piece of code.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType

from hilbench.core.trace import TraceWriter
from hilbench.delay.types import Command, LatchReport
from hilbench.faults.kinds import GATEWAY_FAULT_KINDS
from hilbench.metrics import MetricsAccumulator
from hilbench.metrics.accumulator import SteadyStateModel
from hilbench.track.path import Path as TrackPath
from hilbench.track.projection import Frenet
from hilbench.vehicle.state import VehicleState

__all__ = ["ControllerInfo", "LatchInfo", "RunRecorder", "StepRecord", "faults_block"]


def faults_block(
    *,
    injected: dict[str, int],
    rejected_crc: int,
    rejected_counter: int,
    safe_reactions: int,
    command_fallbacks: int | None,
    state_holds: int | None,
) -> dict[str, object]:
    """The ``faults`` block of metrics.json (docs/faults.md).

    ``injected``: faults the gateway injected, by kind (every kind listed, 0 when none);
    ``rejected_crc`` / ``rejected_counter``: target-angle frames the SBW rejected;
    ``safe_reactions``: entries into the SBW's safe reaction; ``command_fallbacks``: VCU
    commands the bus could not carry, replaced (clip/hold); ``state_holds``: VCU periods
    without a fresh valid state, last command held (None: not known, e.g. a node died).
    """
    return {
        "injected": {k: int(injected.get(k, 0)) for k in GATEWAY_FAULT_KINDS},
        "rejected_crc": rejected_crc,
        "rejected_counter": rejected_counter,
        "safe_reactions": safe_reactions,
        "command_fallbacks": command_fallbacks,
        "state_holds": state_holds,
    }


@dataclass(frozen=True, slots=True)
class LatchInfo:
    """What the SBW reported for one cycle start."""

    report: LatchReport
    fresh: bool
    applied_value: float | None
    overwritten: int


@dataclass(frozen=True, slots=True)
class ControllerInfo:
    """The VCU's own account of one step (not on the bus; the VCU writes it beside the log)."""

    np: int
    nc: int
    delay_bound: int
    tau_est: float
    failed: bool
    solve_s: float | None


@dataclass(frozen=True, slots=True)
class StepRecord:
    """Period k: the state sampled at t_k, the command sent, its delay, the SBW cycles."""

    k: int
    state: VehicleState
    cmd: Command | None
    drawn_delay: float | None
    latches: tuple[LatchInfo, ...] = field(default=())
    controller: ControllerInfo | None = None
    frenet: Frenet | None = None
    """The state's projection on the path if the caller already made it (the simulation's
    end condition does); else the recorder projects (the same tracker, the same numbers)."""


class RunRecorder:
    """Streams records into ``trace.csv`` (optional) and the metrics accumulator."""

    def __init__(
        self,
        track: TrackPath,
        model: SteadyStateModel,
        *,
        ts: float,
        trace_path: Path | None,
        include_timing: bool = True,
    ) -> None:
        self.track = track
        self.metrics = MetricsAccumulator(track, model, ts=ts)
        self.include_timing = include_timing
        self._trace = TraceWriter(trace_path)
        self.steps = 0

    def add(self, rec: StepRecord) -> None:
        st = rec.state
        m = self.metrics
        fr = m.add_sample(st, rec.cmd.value if rec.cmd is not None else 0.0, frenet=rec.frenet)
        if rec.drawn_delay is not None:
            m.add_delay(rec.drawn_delay)
        info = rec.controller
        if info is not None:
            m.add_solver(info.solve_s if self.include_timing else None, info.failed)
        overwritten = 0
        for lat in rec.latches:
            overwritten += lat.overwritten
            rep = lat.report
            if lat.fresh and rep.sent_s is not None:
                m.add_effective_delay(rep.latched_s - rep.sent_s)
        m.add_overwritten(overwritten)
        if self._trace.enabled:  # the row is built only for a trace (a tune evaluation: none)
            self._trace.row(_trace_row(rec, fr, info, overwritten))
        self.steps += 1

    def result(self, *, controller: str, seed: int) -> dict[str, object]:
        return self.metrics.result(
            controller=controller, seed=seed, include_timing=self.include_timing
        )

    def close(self) -> None:
        self._trace.close()

    def __enter__(self) -> RunRecorder:
        return self

    def __exit__(
        self, et: type[BaseException] | None, ev: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()


def _trace_row(
    rec: StepRecord, fr: Frenet, info: ControllerInfo | None, overwritten: int
) -> dict[str, float | int | bool | None]:
    """One trace.csv row of ``rec`` (columns: hilbench.core.trace.TRACE_COLUMNS)."""
    st = rec.state
    row: dict[str, float | int | bool | None] = {
        "k": rec.k,
        "t": st.t,
        "x": st.x,
        "y": st.y,
        "psi": st.psi,
        "vx": st.vx,
        "vy": st.vy,
        "r": st.r,
        "delta": st.delta,
        "delta_rate": st.delta_rate,
        "ay": st.ay,
        "alpha_f": st.alpha_f,
        "alpha_r": st.alpha_r,
        "y_ref": fr.y,
        "e_y": -fr.offset,
        "s": fr.s,
        "x_ref": fr.x,
        "drawn_delay": rec.drawn_delay,
    }
    if rec.cmd is not None:
        row.update(cmd=rec.cmd.value, cmd_seq=rec.cmd.seq)
    if info is not None:
        row.update(
            np=info.np,
            nc=info.nc,
            delay_bound=info.delay_bound,
            tau_est=info.tau_est,
            failed=info.failed,
        )
    if rec.latches:
        lat = rec.latches[0]
        rep = lat.report
        row.update(
            applied_seq=rep.seq,
            applied_value=lat.applied_value,
            applied_sent=rep.sent_s,
            applied_arrived=rep.arrived_s,
        )
    row["overwritten"] = overwritten
    return row
