"""The live model: the figures of a bench run, read incrementally from its run directory.

The view that draws them is ``hilbench/cli/live.py`` (docs/toolbox.md).

:class:`LiveMonitor` follows ``bus.log`` (candump ``-L``, written and flushed line by line by the
recorder) and ``vcu.csv`` (the VCU's own account of each step) of a running or finished run.
Each :meth:`LiveMonitor.poll` reads only the bytes appended since the previous one (a file
offset; a last line still being written waits for its newline), decodes the frames it needs
with the run's DBC codec and returns a :class:`LiveSnapshot`.  Memory is bounded: every history
is a fixed-size window and at most ``max_read_bytes`` are read per poll.

Where the figures come from (the rules are those of ``hilbench.replay``/``hilbench.metrics``):

* simulated time, speed, lateral error: the newest complete VEH_* sample (six frames, one alive
  counter, each passing its E2E guard: :class:`~hilbench.bus.domain.StateAssembler`); speed
  is the body-frame ``vx``; lateral error (Eq. 5) ``e_y`` perpendicular to the path, as
  :class:`~hilbench.metrics.MetricsAccumulator` computes it;
* delays: GW_Diag ``Delay`` (the gateway's drawn delay, ms), current and the last ``recent``;
* overwritten at the latch: the sum of SBW_StatusMailbox ``Overwritten`` over complete latch
  reports (Status, Echo and Mailbox with one alive counter), the decoder's rule;
* deadline misses: the newest HB_<node> ``DeadlineMisses`` of each node, summed;
* solver time: ``vcu.csv`` ``solve_ms``, the last one and the p99 (nearest rank) of the last
  ``solver_window`` steps; failures from its ``failed`` column;
* frame rates per DBC message: over the last ``window_s`` of wall time (what a user watching
  a lockstep run sees; frames already in the log at the first poll are backlog and not
  counted; once the STOP tick is read the window is frozen) and per simulated second over
  the last ``sim_window_s`` of completed periods (frames are binned by the newest sample
  period at the time they are read).

Frames of an ID the DBC does not know, error and remote frames are ``foreign``; a line that is
not candump ``-L`` or a known ID with the wrong length is ``malformed``; frames failing their
CRC are ``crc_errors`` (counted by name as well, ignored otherwise).
"""

from __future__ import annotations

import csv
import math
import time
from collections import Counter, deque
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import can

from hilbench.bus.codec import Codec
from hilbench.bus.domain import LatchAssembler, StateAssembler, StreamGuards
from hilbench.bus.log import parse_candump_lines
from hilbench.bus.messages import (
    BusMessage,
    ClockTick,
    E2EMessage,
    GwDiag,
    Heartbeat,
    SbwStatus,
    SbwStatusEcho,
    SbwStatusMailbox,
    TickPhase,
)
from hilbench.core.build import max_steps
from hilbench.errors import BusError
from hilbench.live.network import LiveNetwork, NetworkView
from hilbench.live.plane import PlaneMap, PlaneView
from hilbench.live.tail import TailReader
from hilbench.network.plan import bus_bitrates
from hilbench.scenario import Scenario
from hilbench.track import make_track
from hilbench.track.projection import PathTracker
from hilbench.vehicle import VehicleParams

__all__ = ["FrameRate", "LiveMonitor", "LiveSnapshot"]

#: Frames the monitor decodes; every other known frame is only counted (and length-checked).
_DECODED = frozenset(
    {
        "CLK_Tick",
        "GW_Diag",
        "SBW_Status",
        "SBW_StatusEcho",
        "SBW_StatusMailbox",
        "HB_VCU",
        "HB_GW",
        "HB_SBW",
        "VEH_Stamp",
        "VEH_Position",
        "VEH_Heading",
        "VEH_Velocity",
        "VEH_Lateral",
        "VEH_Steering",
    }
)


@dataclass(frozen=True, slots=True)
class FrameRate:
    """Frames of one DBC message: total so far, per wall second, per simulated second (Hz)."""

    total: int
    wall_hz: float
    sim_hz: float


@dataclass(frozen=True, slots=True)
class LiveSnapshot:
    """The figures of a run as far as its log goes (units in the field names; None: not seen)."""

    scenario: str
    clock: str
    ts_s: float
    log_exists: bool
    frames: int
    foreign: int
    malformed: int
    crc_errors: int
    counter_errors: int
    k: int | None
    """Period of the newest vehicle sample (t = k Ts)."""
    sim_time_s: float | None
    x_m: float | None
    speed_mps: float | None
    lateral_error_m: float | None
    max_abs_lateral_error_m: float | None
    delay_ms: float | None
    recent_delays_ms: tuple[float, ...]
    max_delay_ms: float | None
    delays: int
    overwritten: int
    latches: int
    deadline_misses: int
    deadline_misses_by_node: dict[str, int]
    solve_ms_last: float | None
    solve_ms_p99: float | None
    solves: int
    solver_failures: int
    frames_wall_hz: float
    frames_sim_hz: float
    by_name: dict[str, FrameRate] = field(default_factory=dict)
    stopped: bool = False
    """The plant's STOP tick is in the log (the run ended)."""
    caught_up: bool = True
    """This poll reached the end of bus.log (False while a backlog is being read)."""
    pending_bytes: int = 0
    wall_s: float = 0.0
    """Wall time since the monitor was made, s."""
    s_m: float | None = None
    """The vehicle's foot point on the path: its arc length s from the run's start, m."""
    path_length_m: float = 0.0
    """The run's length along the path (s_end - s_start; every lap), m."""
    lap: int | None = None
    """The lap the vehicle is on (1-based; 1 on an open path)."""
    laps: int = 1
    plane: PlaneView | None = None
    """The road and the driven path in the plane (:mod:`hilbench.live.plane`)."""
    network: NetworkView | None = None
    """The bus load of the log and the target angle's latency (:mod:`hilbench.live.network`)."""

    @property
    def speed_kmh(self) -> float | None:
        return None if self.speed_mps is None else 3.6 * self.speed_mps

    def to_dict(self) -> dict[str, object]:
        """JSON-ready data (``speed_kmh`` included)."""
        out = asdict(self)
        out["speed_kmh"] = self.speed_kmh
        out["recent_delays_ms"] = list(self.recent_delays_ms)
        return out


def _p99(values: deque[float]) -> float | None:
    """Nearest-rank 99th percentile."""
    if not values:
        return None
    ordered = sorted(values)
    return ordered[max(0, math.ceil(0.99 * len(ordered)) - 1)]


class LiveMonitor:
    """Incremental reader of ``run_dir`` (bus.log, vcu.csv) for the live view.

    ``codec`` must be the monitor's own (a codec keeps receive-counter state): the scenario's
    DBC, the repository's by default.  ``clock`` (s, monotonic) times the wall-rate window.
    """

    def __init__(
        self,
        run_dir: Path,
        scenario: Scenario,
        codec: Codec | None = None,
        *,
        window_s: float = 2.0,
        sim_window_s: float = 1.0,
        recent: int = 10,
        solver_window: int = 250,
        max_read_bytes: int = 1 << 20,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.run_dir = Path(run_dir)
        self.scenario = scenario
        self.codec = codec if codec is not None else Codec()
        params = VehicleParams.from_config(scenario.vehicle)
        self.track = make_track(scenario.track, speed_mps=scenario.vx_mps, mu=params.mu)
        self.expected_periods = max_steps(scenario, self.track)
        """Periods the plant will run (``duration_s``, or until the end of the track)."""
        self._tracker = PathTracker(self.track)
        self._plane = PlaneMap(self.track)
        self.window_s = window_s
        self.sim_periods = max(1, round(sim_window_s / scenario.ts_s))
        self.recent = recent
        self.solver_window = solver_window
        self.max_read_bytes = max_read_bytes
        self._clock = clock
        self._t0 = clock()
        db = self.codec.database
        self._known = {(m.frame_id, m.is_extended_frame): (m.name, m.length) for m in db.messages}
        self._bus_rates = bus_bitrates(scenario, db)
        self._log = TailReader(self.run_dir / "bus.log")
        self._vcu = TailReader(self.run_dir / "vcu.csv")
        self._reset()
        self._reset_vcu()

    def _reset(self) -> None:
        self._frames = self._foreign = self._malformed = self._crc = 0
        self._by_name: Counter[str] = Counter()
        self._guards = StreamGuards()
        self._states = StateAssembler()
        self._k: int | None = None
        self.states = 0
        """Vehicle-state samples seen."""
        self.states_off_period = 0
        """Of those, samples off the scenario's Ts grid, in the previous one's period, two
        periods on, or older than the previous one (a Ts mismatch or a reversed log)."""
        self._t: float | None = None
        self._x: float | None = None
        self._vx: float | None = None
        self._ey: float | None = None
        self._ey_max: float | None = None
        self._s: float | None = None
        self._plane.clear()
        self._delays: deque[float] = deque(maxlen=self.recent)
        self._delay_max: float | None = None
        self._n_delays = 0
        self._latch = LatchAssembler()
        self._net = LiveNetwork(self._bus_rates)
        self._overwritten = 0
        self._latches = 0
        self._misses: dict[str, int] = {}
        self._stopped = False
        self._frozen = False
        self._stop_wall: float | None = None
        self._wall: deque[tuple[float, Counter[str]]] = deque()
        self._sim: deque[tuple[int, Counter[str]]] = deque(maxlen=self.sim_periods + 2)

    def _reset_vcu(self) -> None:
        self._vcu_cols: dict[str, int] | None = None
        self._solve: deque[float] = deque(maxlen=self.solver_window)
        self._solves = 0
        self._failures = 0

    # ----------------------------------------------------------------------------- reading
    def poll(self) -> LiveSnapshot:
        """Read what was appended since the previous poll; the figures as of now."""
        restarts = self._log.restarts
        lines = self._log.read_lines(self.max_read_bytes)
        if self._log.restarts != restarts:
            self._reset()
        fresh: Counter[str] = Counter()
        for frame in parse_candump_lines(lines):
            self._frame(frame, fresh)
        self._malformed += self._log.dropped
        self._log.dropped = 0
        now = self._clock()
        if not self._frozen:
            # the oldest entry only opens the window: its frames came before it (at the first
            # poll: the backlog), so they are not counted
            self._wall.append((now, fresh))
            while len(self._wall) > 1 and self._wall[1][0] <= now - self.window_s:
                self._wall.popleft()
            if self._stopped:
                self._frozen = True  # the run ended: keep the rates of its last window
                self._stop_wall = now  # and the wall clock stops where the STOP was seen
        self._read_vcu()
        return self._snapshot(now)

    def _frame(self, frame: can.Message | None, fresh: Counter[str]) -> None:
        self._frames += 1
        if frame is None:
            self._malformed += 1
            return
        self._net.frame(frame)
        if frame.is_error_frame or frame.is_remote_frame:
            self._foreign += 1
            return
        known = self._known.get((frame.arbitration_id, frame.is_extended_id))
        if known is None:
            self._foreign += 1
            return
        name, length = known
        if len(frame.data) != length:
            self._malformed += 1
            return
        self._by_name[name] += 1
        fresh[name] += 1
        k = -1 if self._k is None else self._k
        if not self._sim or self._sim[-1][0] != k:
            self._sim.append((k, Counter()))
        self._sim[-1][1][name] += 1
        if name not in _DECODED:
            return
        try:
            msg = self.codec.decode(frame)
        except BusError:
            self._malformed += 1
            return
        if msg is None:
            return
        e2e = msg.e2e if isinstance(msg, E2EMessage) else None
        if e2e is not None and not e2e.crc_ok:
            self._crc += 1
            return
        self._message(msg)

    def _message(self, msg: BusMessage) -> None:
        st = self._states.add(msg)
        if st is not None:
            x = st.t / self.scenario.ts_s
            k = round(x)
            self.states += 1
            prev_t, prev_k = self._t, self._k
            if (
                abs(x - k) > 0.05
                or (prev_t is not None and st.t < prev_t)
                or (prev_k is not None and k in (prev_k, prev_k + 2))
            ):
                self.states_off_period += 1  # not one state per period of the scenario's Ts
            self._k = k
            self._t, self._x, self._vx = st.t, st.x, st.vx
            foot = self._tracker.update(st.x, st.y)
            self._plane.add(st.x, st.y)
            ey = -foot.offset
            if math.isfinite(foot.s):
                self._s = foot.s - self.track.s_start
            if math.isfinite(ey):
                self._ey = ey
                self._ey_max = max(abs(ey), self._ey_max or 0.0)
            return
        if isinstance(msg, Heartbeat):
            self._misses[msg.node.name] = msg.deadline_misses
            return
        if not isinstance(msg, ClockTick | GwDiag | SbwStatus | SbwStatusEcho | SbwStatusMailbox):
            return
        if not self._guards.judge(msg):
            return
        if isinstance(msg, ClockTick):
            self._stopped = self._stopped or msg.phase == TickPhase.STOP
        elif isinstance(msg, GwDiag):
            ms = 1e3 * msg.delay_s
            self._delays.append(ms)
            self._n_delays += 1
            self._delay_max = ms if self._delay_max is None else max(self._delay_max, ms)
        else:
            self._latch_part(msg)

    def _latch_part(self, msg: SbwStatus | SbwStatusEcho | SbwStatusMailbox) -> None:
        """Count a latch report once all three parts (one alive counter) are in."""
        parts = self._latch.add(msg)
        if parts is not None:
            self._overwritten += parts.mailbox.overwritten
            self._latches += 1
            self._net.latch(parts)

    def _read_vcu(self) -> None:
        restarts = self._vcu.restarts
        lines = self._vcu.read_lines(self.max_read_bytes)
        if self._vcu.restarts != restarts:
            self._reset_vcu()
        for row in csv.reader(lines):
            if not row:
                continue
            if self._vcu_cols is None:
                self._vcu_cols = {name: i for i, name in enumerate(row)}
                continue
            try:
                solve = float(row[self._vcu_cols["solve_ms"]])
                failed = row[self._vcu_cols["failed"]] == "1"
            except (KeyError, IndexError, ValueError):
                continue
            self._solve.append(solve)
            self._solves += 1
            self._failures += int(failed)

    # ----------------------------------------------------------------------------- output
    def _rates(self) -> tuple[dict[str, float], dict[str, float], float, float]:
        wall: Counter[str] = Counter()
        span_w = self._wall[-1][0] - self._wall[0][0] if self._wall else 0.0
        for _, counts in list(self._wall)[1:]:
            wall.update(counts)
        k_now = -1 if self._k is None else self._k
        sim: Counter[str] = Counter()
        done = [(k, c) for k, c in self._sim if k_now - self.sim_periods <= k < k_now and k >= 0]
        for _, counts in done:
            sim.update(counts)
        span_s = (done[-1][0] - done[0][0] + 1) * self.scenario.ts_s if done else 0.0
        w = {n: c / span_w for n, c in wall.items()} if span_w > 0 else {}
        s = {n: c / span_s for n, c in sim.items()} if span_s > 0 else {}
        return w, s, sum(w.values()), sum(s.values())

    def _snapshot(self, now: float) -> LiveSnapshot:
        wall, sim, wall_total, sim_total = self._rates()
        by_name = {
            n: FrameRate(total=c, wall_hz=wall.get(n, 0.0), sim_hz=sim.get(n, 0.0))
            for n, c in sorted(self._by_name.items())
        }
        scn = self.scenario
        return LiveSnapshot(
            scenario=scn.name,
            clock=scn.clock.mode,
            ts_s=scn.ts_s,
            log_exists=self._log.path.exists(),
            frames=self._frames,
            foreign=self._foreign,
            malformed=self._malformed,
            crc_errors=self._crc,
            counter_errors=self._guards.rejected_counter + self._states.guards.rejected_counter,
            k=self._k,
            sim_time_s=self._t,
            x_m=self._x,
            speed_mps=self._vx,
            lateral_error_m=self._ey,
            max_abs_lateral_error_m=self._ey_max,
            delay_ms=self._delays[-1] if self._delays else None,
            recent_delays_ms=tuple(self._delays),
            max_delay_ms=self._delay_max,
            delays=self._n_delays,
            overwritten=self._overwritten,
            latches=self._latches,
            deadline_misses=sum(self._misses.values()),
            deadline_misses_by_node=dict(sorted(self._misses.items())),
            solve_ms_last=self._solve[-1] if self._solve else None,
            solve_ms_p99=_p99(self._solve),
            solves=self._solves,
            solver_failures=self._failures,
            frames_wall_hz=wall_total,
            frames_sim_hz=sim_total,
            by_name=by_name,
            stopped=self._stopped,
            caught_up=self._log.eof,
            pending_bytes=self._log.pending,
            wall_s=(now if self._stop_wall is None else self._stop_wall) - self._t0,
            s_m=self._s,
            path_length_m=self.track.s_end - self.track.s_start,
            lap=self._lap(),
            laps=self.track.laps if self.track.closed else 1,
            plane=self._plane.view(),
            network=self._net.view(),
        )

    def _lap(self) -> int | None:
        if self._s is None:
            return None
        if not self.track.closed or self.track.length <= 0:
            return 1
        laps = self.track.laps
        return min(laps, max(1, math.floor(self._s / self.track.length) + 1))
