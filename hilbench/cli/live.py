"""The live view of a bench run: a rich panel redrawn ~4 times a second (docs/toolbox.md).

:func:`render` turns a :class:`~hilbench.live.LiveSnapshot` into a compact panel (a
header line, a progress bar in simulated time, a table of the values and a table of frame
rates per DBC message); :func:`live_view` runs it under ``rich.live.Live`` with a refresh
thread that polls the run directory.  On a console that is not a terminal the view is off
(nothing is drawn, nothing is polled): a pipe or a CI log gets only what the command prints
after the run.  ``hilbench watch RUN_DIR`` shows the same view for a run directory another
process is writing.
"""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.console import Console, ConsoleOptions, Group, RenderableType, RenderResult
from rich.live import Live
from rich.measure import Measurement
from rich.panel import Panel
from rich.progress_bar import ProgressBar
from rich.table import Table
from rich.text import Text

from hilbench.cli.common import console as out_console
from hilbench.cli.common import guarded
from hilbench.errors import ConfigError, HilbenchError, InputError, ScenarioError

if TYPE_CHECKING:
    from hilbench.live import LiveMonitor, LiveSnapshot
    from hilbench.nodes.context import BenchContext

__all__ = ["LiveView", "live_view", "render", "watch"]

_DASH = "-"
_CATCH_UP_POLLS = 64
"""Polls at most when the view closes, to read what the run wrote last."""


def _num(value: float | None, fmt: str, unit: str = "") -> str:
    return _DASH if value is None else f"{value:{fmt}}{unit}"


def _seen(s: LiveSnapshot) -> int:
    """Periods in the log so far (newest sample period + 1)."""
    return 0 if s.k is None else s.k + 1


def _progress(s: LiveSnapshot) -> str:
    """``s 412.3 of 1150.2 m (35.8 %)``, with ``lap 1 of 2`` on a circuit driven more than once."""
    if s.s_m is None or s.path_length_m <= 0:
        return _DASH
    pct = 100.0 * min(max(s.s_m / s.path_length_m, 0.0), 1.0)
    text = f"s {s.s_m:.1f} of {s.path_length_m:.1f} m ({pct:.1f} %)"
    if s.laps > 1 and s.lap is not None:
        text += f"  lap {s.lap} of {s.laps}"
    return text


def _values(s: LiveSnapshot) -> list[tuple[str, str]]:
    """(label, value) rows of the values block."""
    from hilbench.cli.live_network import network_rows  # numpy: not at CLI start-up

    k = _DASH if s.k is None else str(s.k)
    kmh = _num(s.speed_kmh, ".1f", " km/h")
    recent = " ".join(f"{d:.1f}" for d in s.recent_delays_ms)
    nodes = ", ".join(f"{n} {v}" for n, v in s.deadline_misses_by_node.items())
    return [
        ("sim time", f"{_num(s.sim_time_s, '.2f', ' s')}  (period {k})"),
        ("speed", f"{_num(s.speed_mps, '.2f', ' m/s')}  {kmh}"),
        ("along the path", _progress(s)),
        (
            "lateral error",
            f"{_num(s.lateral_error_m, '+.3f', ' m')}  (max |e_y| "
            f"{_num(s.max_abs_lateral_error_m, '.3f', ' m')})",
        ),
        (
            "delay",
            f"{_num(s.delay_ms, '.1f', ' ms')}  (max {_num(s.max_delay_ms, '.1f', ' ms')}, "
            f"{s.delays} drawn)",
        ),
        ("recent delays", f"{recent} ms" if recent else _DASH),
        ("overwritten at latch", f"{s.overwritten}  (of {s.latches} latches)"),
        ("deadline misses", f"{s.deadline_misses}" + (f"  ({nodes})" if nodes else "")),
        (
            "solver time",
            f"last {_num(s.solve_ms_last, '.2f', ' ms')}  "
            f"p99 {_num(s.solve_ms_p99, '.2f', ' ms')}  "
            f"({s.solver_failures} failed of {s.solves})",
        ),
        (
            "frames",
            f"{s.frames} total  {s.frames_wall_hz:.0f}/s wall  {s.frames_sim_hz:.0f}/s sim",
        ),
        (
            "bad frames",
            f"foreign {s.foreign}  malformed {s.malformed}  CRC {s.crc_errors}  "
            f"counter {s.counter_errors}",
        ),
        *network_rows(s.network),
    ]


def _values_text(s: LiveSnapshot) -> Text:
    rows = _values(s)
    pad = max(len(label) for label, _ in rows) + 2
    text = Text(no_wrap=True, overflow="ellipsis")
    for i, (label, value) in enumerate(rows):
        if i:
            text.append("\n")
        text.append(label.ljust(pad), style="bold")
        text.append(value)
    return text


_HEADS = ("frame", "wall/s", "sim/s", "total")
_GAP = 4


def _cells(cells: tuple[str, str, str, str], widths: list[int]) -> str:
    """One group's cells: the name left-aligned, the numbers right-aligned, one space apart."""
    nums = [c.rjust(n) for c, n in zip(cells[1:], widths[1:], strict=True)]
    return " ".join([cells[0].ljust(widths[0]), *nums])


class _Rates:
    """Frame rates per DBC message, in as many side-by-side column groups as the width allows
    (at most 3), so the panel stays short enough for a 24-line terminal.  Plain text: a rich
    Table costs ~10x more to draw, and the view redraws 4 times a second beside the nodes."""

    def __init__(self, snap: LiveSnapshot) -> None:
        self.rows = [
            (name, f"{r.wall_hz:.0f}", f"{r.sim_hz:.0f}", str(r.total))
            for name, r in snap.by_name.items()
        ]

    def _chunks(self, groups: int) -> list[list[tuple[str, str, str, str]]]:
        per = max(1, -(-len(self.rows) // groups))
        return [self.rows[g * per : (g + 1) * per] for g in range(groups)]

    @staticmethod
    def _widths(chunk: list[tuple[str, str, str, str]]) -> list[int]:
        return [max([len(h)] + [len(r[c]) for r in chunk]) for c, h in enumerate(_HEADS)]

    def width(self, groups: int) -> int:
        """Width of the block in ``groups`` column groups (characters)."""
        chunks = self._chunks(groups)
        return sum(sum(self._widths(c)) + 3 for c in chunks) + _GAP * (len(chunks) - 1)

    def groups(self, max_width: int) -> int:
        """The most column groups (3, 2, 1; no more than rows) that fit ``max_width``."""
        fits = (g for g in (3, 2) if g <= len(self.rows) and self.width(g) <= max_width)
        return next(fits, 1)

    def text(self, groups: int) -> Text:
        """The block in ``groups`` side-by-side column groups."""
        chunks = self._chunks(groups)
        widths = [self._widths(c) for c in chunks]
        text = Text(no_wrap=True, overflow="ellipsis")
        for i in range(len(chunks[0]) + 1):
            if i:
                text.append("\n")
            for g, (chunk, w) in enumerate(zip(chunks, widths, strict=True)):
                if g:
                    text.append(" " * _GAP)
                if i == 0:
                    cells, style = _HEADS, "bold"
                elif i - 1 < len(chunk):
                    cells, style = chunk[i - 1], ""
                else:
                    cells, style = ("", "", "", ""), ""
                text.append(_cells(cells, w), style=style)
        return text

    def __rich_console__(self, console: Console, options: ConsoleOptions) -> RenderResult:
        yield self.text(self.groups(options.max_width))

    def __rich_measure__(self, console: Console, options: ConsoleOptions) -> Measurement:
        w = min(self.width(self.groups(options.max_width)), options.max_width)
        return Measurement(w, w)


def _state(s: LiveSnapshot) -> Text:
    if not s.log_exists:
        return Text("waiting for bus.log", style="yellow")
    if s.stopped:
        return Text("stopped (STOP tick)", style="green")
    if not s.caught_up:
        return Text("reading backlog", style="yellow")
    return Text("running", style="cyan")


def render(
    snap: LiveSnapshot,
    *,
    interface: str | None = None,
    periods: tuple[int, int | None] | None = None,
    error: str | None = None,
) -> RenderableType:
    """The live panel of ``snap``.

    ``periods`` = (done, total) for the progress bar (total None: unknown); by default the
    snapshot's period count.  ``error``: a line to show (the monitor could not read).
    """
    head = Text.assemble(
        (snap.scenario, "bold"),
        f"  interface {interface or _DASH}  clock {snap.clock}  Ts {1e3 * snap.ts_s:g} ms  ",
        _state(snap),
    )
    done, total = periods if periods is not None else (_seen(snap), None)
    if snap.stopped and snap.caught_up:
        # the run is over: the periods it ran are all of it (with duration_s null the total
        # was the track's upper bound, and a finished run showed 67 % beside "stopped")
        done = max(done, _seen(snap))
        total = done
    bar = Table.grid(padding=(0, 2))
    bar.add_column(width=28)
    bar.add_column(no_wrap=True)
    t_done = done * snap.ts_s
    of = "" if total is None else f"/{total}"
    t_of = "" if total is None else f"/{total * snap.ts_s:.2f}"
    bar.add_row(
        ProgressBar(total=float(total) if total else None, completed=float(done), width=28),
        f"{done}{of} periods  {t_done:.2f}{t_of} s sim  {snap.wall_s:.1f} s wall",
    )
    parts: list[RenderableType] = [head, bar, _values_text(snap), _Rates(snap)]
    if snap.plane is not None:
        from hilbench.cli.live_plane import plane_text  # numpy: not at CLI start-up

        parts.append(plane_text(snap.plane))
    if error is not None:
        parts.append(Text(error, style="red"))
    return Panel(Group(*parts), title="hilbench live", title_align="left")


class LiveView:
    """Polls a :class:`LiveMonitor` and redraws its panel; ``progress`` is run_bench's callback.

    Active only on a terminal console (``active``); otherwise every method is cheap and the
    console is left alone.
    """

    def __init__(
        self,
        console: Console,
        monitor: LiveMonitor,
        *,
        total: int | None = None,
        interface: str | None = None,
        refresh_hz: float = 4.0,
    ) -> None:
        self.console = console
        self.monitor = monitor
        self.interface = interface
        self.period_s = 1.0 / refresh_hz if refresh_hz > 0 else 0.25
        self.active = console.is_terminal and not console.is_dumb_terminal
        self.snapshot: LiveSnapshot | None = None
        self.error: str | None = None
        self.renders = 0
        self._done: int | None = None
        self._total = total
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._live: Live | None = None

    def progress(self, done: int, total: int) -> None:
        """Periods done and the total (the plant's progress callback; any thread)."""
        self._done, self._total = done, total

    def periods(self, snap: LiveSnapshot) -> tuple[int, int | None]:
        """(done, total) for the bar: the callback's, else the log's newest period."""
        done = self._done if self._done is not None else _seen(snap)
        return done, self._total

    def refresh(self) -> LiveSnapshot | None:
        """Poll the monitor and redraw (what the refresh thread does every period)."""
        with self._lock:
            try:
                self.snapshot = self.monitor.poll()
            except (OSError, HilbenchError) as exc:
                self.error = f"cannot read the run directory: {exc}"
            if self._live is not None and self.snapshot is not None:
                panel = render(
                    self.snapshot,
                    interface=self.interface,
                    periods=self.periods(self.snapshot),
                    error=self.error,
                )
                self._live.update(panel, refresh=True)
                self.renders += 1
            return self.snapshot

    def _loop(self) -> None:
        while not self._stop.wait(self.period_s):
            self.refresh()

    def start(self) -> None:
        """Start drawing (idempotent; nothing on a console that is not a terminal)."""
        if not self.active or self._live is not None:
            return
        self._live = Live(console=self.console, auto_refresh=False, transient=False)
        self._live.start()
        self.refresh()
        self._thread = threading.Thread(target=self._loop, name="hilbench-live", daemon=True)
        self._thread.start()

    @contextmanager
    def sidecar(self, ctx: BenchContext) -> Iterator[None]:
        """run_bench's sidecar: start once every node is up (bus.log and vcu.csv are then the
        new run's), label the bus as the nodes opened it; :meth:`stop` ends the view."""
        self.interface = f"{ctx.interface} {ctx.channel}"
        self.start()
        yield

    def stop(self) -> None:
        """Stop the thread, read the rest of the log, draw the last panel and leave it."""
        if self._live is None:
            return
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        for _ in range(_CATCH_UP_POLLS):
            snap = self.refresh()
            if snap is None or snap.caught_up:
                break
        self._live.stop()
        self._live = None


@contextmanager
def live_view(
    console: Console,
    monitor: LiveMonitor,
    progress_total: int | None = None,
    *,
    interface: str | None = None,
    refresh_hz: float = 4.0,
    deferred: bool = False,
) -> Iterator[LiveView]:
    """Show ``monitor``'s run live on ``console`` while the block runs (terminal only).

    Pass ``view.progress`` as run_bench's ``progress`` callback; ``progress_total`` is the
    period count the bar starts with (the callback's total replaces it).  ``deferred``: start
    only when ``view.sidecar`` is entered (pass it as run_bench's ``sidecar``), so that a
    previous run's files in the run directory are never shown.  The last panel stays on
    screen when the block ends, also on an error or Ctrl-C.
    """
    view = LiveView(
        console, monitor, total=progress_total, interface=interface, refresh_hz=refresh_hz
    )
    try:
        if not deferred:
            view.start()
        yield view
    finally:
        view.stop()


# -- hilbench watch --------------------------------------------------------------------------
_FOLLOW_S = 0.25


def _follow(monitor: LiveMonitor, until_stop: bool, idle_s: float | None) -> LiveSnapshot:
    """Poll until the log is read to its end, and (``until_stop``) the STOP tick is in it or
    no frame came for ``idle_s``; Ctrl-C ends it early."""
    snap = monitor.poll()
    last, quiet_since = snap.frames, time.monotonic()
    try:
        while True:
            if snap.caught_up and (not until_stop or snap.stopped):
                return snap
            if idle_s is not None and time.monotonic() - quiet_since > idle_s:
                return snap
            if snap.caught_up:
                time.sleep(_FOLLOW_S)
            snap = monitor.poll()
            if snap.frames != last:
                last, quiet_since = snap.frames, time.monotonic()
    except KeyboardInterrupt:
        return snap


def _follow_live(view: LiveView, idle_s: float | None) -> None:
    last, quiet_since = -1, time.monotonic()
    try:
        while True:
            time.sleep(_FOLLOW_S)
            snap = view.snapshot
            if snap is None:
                continue
            if snap.caught_up and snap.stopped:
                return
            if snap.frames != last:
                last, quiet_since = snap.frames, time.monotonic()
            elif idle_s is not None and time.monotonic() - quiet_since > idle_s:
                return
    except KeyboardInterrupt:
        return


def check_watched(monitor: LiveMonitor, snap: LiveSnapshot, run_dir: Path) -> None:
    """Refuse (InputError) to show figures of a run that is not in RUN_DIR: no log, a log
    with no decodable period (empty, only foreign or invalid frames), most of the bench's
    frames failing their E2E checks (a reversed log), or states that are not one per period
    of the scenario's Ts."""
    from hilbench.replay.decode import check_e2e_share

    log = run_dir / "bus.log"
    if not snap.log_exists:
        raise InputError(f"{log}: expected the run's candump log, got no such file")
    ours = snap.frames - snap.foreign - snap.malformed
    if snap.k is None:
        raise InputError(
            f"{log}: no decodable period in {snap.frames} frames ({snap.foreign} foreign, "
            f"{snap.malformed} malformed, {snap.crc_errors} bad CRC); expected a candump log "
            "of a hilbench run"
        )
    check_e2e_share(log, snap.crc_errors + snap.counter_errors, ours)
    if 2 * monitor.states_off_period > max(1, monitor.states - 1):
        raise InputError(
            f"{log}: the log does not match the scenario's ts_s = {snap.ts_s:g} s "
            f"({monitor.states_off_period} of {monitor.states} states off its periods); give "
            "the run's own scenario (--scenario)"
        )


@guarded
def watch(
    run_dir: Annotated[
        Path,
        typer.Argument(
            help="Run directory (bus.log, vcu.csv, scenario.yaml).",
            metavar="RUN_DIR",
            show_default=False,
        ),
    ],
    *,
    scenario: Annotated[
        Path | None,
        typer.Option(
            "--scenario", "-s", help="The run's scenario (default: scenario.yaml in RUN_DIR)."
        ),
    ] = None,
    once: Annotated[
        bool, typer.Option("--once", help="Show what is in the log now, once, and exit.")
    ] = False,
    idle_timeout: Annotated[
        float | None,
        typer.Option(
            "--idle-timeout", help="Stop when no frame came for this many seconds.", min=0.0
        ),
    ] = None,
    json_out: Annotated[
        bool, typer.Option("--json", help="Print the last snapshot as JSON instead.")
    ] = False,
) -> None:
    """Show the live view of a run another process is writing (or has written).

    Follows RUN_DIR/bus.log until the plant's STOP tick (or Ctrl-C, or --idle-timeout).
    """
    from hilbench.core.build import build_codec
    from hilbench.live import LiveMonitor
    from hilbench.scenario import load_scenario

    if not run_dir.is_dir():
        raise ConfigError(f"{run_dir}: no such run directory (expected a run's --out directory)")
    scn_path = scenario if scenario is not None else run_dir / "scenario.yaml"
    if not scn_path.is_file():
        raise ScenarioError(str(scn_path), "", "expected the run's scenario file (give --scenario)")
    scn = load_scenario(scn_path)
    monitor = LiveMonitor(run_dir, scn, build_codec(scn, base_dir=scn_path.parent))
    live = out_console.is_terminal and not out_console.is_dumb_terminal
    if once or json_out or not live:
        snap = _follow(monitor, until_stop=not once, idle_s=idle_timeout)
        check_watched(monitor, snap, run_dir)
        if json_out:
            typer.echo(json.dumps(snap.to_dict(), sort_keys=True, indent=2))
        else:
            total = monitor.expected_periods
            out_console.print(render(snap, periods=(_seen(snap), total)))
        return
    with live_view(out_console, monitor, monitor.expected_periods) as view:
        _follow_live(view, idle_timeout)
