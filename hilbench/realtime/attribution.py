"""Who caused each realtime deadline miss: the host, the bench, or neither (docs/bench.md).

Pure functions over two records a realtime run keeps:

* each node's misses (:class:`Miss`): the event's wall-clock deadline, when the node saw it was
  late, the design budget of the step that led to it (one period, or the time between two
  plant events) and the thread CPU time that step really used;
* the stall probe's gaps (:class:`Gap`): intervals in which a top-priority (SCHED_FIFO 90)
  thread pinned to one CPU, waking every millisecond, could not run -- the CPU was taken from
  the guest (hypervisor) or from every task on it.

A miss is a **host stall** when the stall time inside the miss window ``[deadline - budget,
seen]`` accounts for its lateness: without the stalls it would have been within ``tol_s``.
Stalls of every CPU count, not only of the CPU the node ran on: the nodes are a pipeline
(the VCU waits for the plant's state, the plant for the gateway's frames), so a stall of the
CPU that ran the plant delays the VCU too, and a node can be moved to another CPU while the
one it was queued on is stalled (measured: after a 100 ms stall half the catch-up misses were
seen on the other CPU).  Otherwise it is a **bench overrun** when the node's own step used more CPU
than ``OVERRUN_FRACTION`` of its budget (the bench could not keep up with itself: the step is
named; stall time inside the window is taken off its CPU time first, since a stalled
virtual CPU's clock runs on and the guest counts the stall as the thread's CPU time), and
**other** when neither holds (another task had the CPU, a frame came late, ...).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

__all__ = [
    "OVERRUN_FRACTION",
    "Attribution",
    "Gap",
    "Miss",
    "attribute",
    "classify",
    "run_starts",
    "stalled_s",
]

OVERRUN_FRACTION = 0.9
"""A step whose thread CPU time exceeds this fraction of its budget overran (its own work)."""

HOST, OVERRUN, OTHER = "host-stall", "bench-overrun", "other"


@dataclass(frozen=True, slots=True)
class Gap:
    """The probe on ``cpu`` could not run from ``start`` to ``end`` (``time.time()`` s)."""

    cpu: int
    start: float
    end: float


@dataclass(frozen=True, slots=True)
class Miss:
    """One deadline miss of ``node`` (wall times on the ``time.time()`` scale, s).

    ``step``: what the node was doing for this event (e.g. ``controller step``);
    ``budget_s``: wall time the design gives that step; ``work_cpu_s``: the thread CPU time
    it used; ``tol_s``: how late the node may be before it counts a miss; ``cpu``: the CPU the
    node ran on when it saw the miss (None: unknown, gaps of every CPU count).
    """

    node: str
    t_s: float
    deadline: float
    seen: float
    budget_s: float
    work_cpu_s: float
    step: str
    tol_s: float = 0.0
    cpu: int | None = None

    @property
    def late_s(self) -> float:
        return self.seen - self.deadline


def _merged(intervals: Iterable[tuple[float, float]]) -> list[tuple[float, float]]:
    out: list[tuple[float, float]] = []
    for a, b in sorted(intervals):
        if out and a <= out[-1][1]:
            out[-1] = (out[-1][0], max(out[-1][1], b))
        else:
            out.append((a, b))
    return out


def stalled_s(gaps: Sequence[Gap], start: float, end: float, cpu: int | None = None) -> float:
    """Seconds of ``[start, end]`` covered by the gaps of ``cpu`` (None: of any CPU)."""
    spans = ((g.start, g.end) for g in gaps if cpu is None or g.cpu == cpu)
    total = 0.0
    for a, b in _merged(spans):
        lo, hi = max(a, start), min(b, end)
        if hi > lo:
            total += hi - lo
    return total


def classify(
    miss: Miss,
    gaps: Sequence[Gap],
    *,
    own_cpu_only: bool = False,
    since: float | None = None,
) -> str:
    """``host-stall``, ``bench-overrun`` or ``other`` (module docstring).  ``own_cpu_only``:
    count only the stalls of the CPU the node was seen on (a node pinned to its CPU with no
    pipeline partner, e.g. a probe test); by default every CPU's stalls count.  ``since``:
    where the miss window starts when the miss is one of a run of consecutive misses (the
    window of the run's first; :func:`attribute` finds the runs)."""
    cpu = miss.cpu if own_cpu_only else None
    start = miss.deadline - miss.budget_s if since is None else min(since, miss.deadline)
    stall = stalled_s(gaps, start, miss.seen, cpu)
    if miss.late_s - stall <= miss.tol_s:
        return HOST
    # a stalled vCPU's clock runs on, so a stall inside the step inflates its thread CPU time
    # as the guest measures it: the step's own work is what is left without the stalls
    if miss.work_cpu_s - stall > OVERRUN_FRACTION * miss.budget_s:
        return OVERRUN
    return OTHER


@dataclass(frozen=True)
class Attribution:
    """Every miss of a run, attributed; ``unrecorded``: misses counted but not kept."""

    misses: int
    host_stalls: int
    bench_overruns: int
    other: int
    unrecorded: int
    by_node: dict[str, dict[str, int]]
    overrun_steps: dict[str, int]
    probe_ok: bool

    @property
    def verdict(self) -> str:
        if self.misses == 0:
            return "clean"
        if self.bench_overruns:
            return f"bench overruns ({self.bench_overruns})"
        if not self.probe_ok:
            return f"unattributed ({self.misses} misses, no stall probe)"
        if self.host_stalls == self.misses:
            return f"host-limited ({self.misses} misses, all host stalls)"
        rest = self.other + self.unrecorded
        return f"host-limited ({self.misses} misses: {self.host_stalls} host stalls, {rest} other)"

    def as_dict(self) -> dict[str, object]:
        return {
            "verdict": self.verdict,
            "misses": self.misses,
            "host_stalls": self.host_stalls,
            "bench_overruns": self.bench_overruns,
            "other": self.other,
            "unrecorded": self.unrecorded,
            "by_node": self.by_node,
            "overrun_steps": self.overrun_steps,
        }


def run_starts(misses: Sequence[Miss]) -> list[float]:
    """For each miss, where its window starts: ``deadline - budget``, or, when the node's
    previous event was a miss too (its deadline one budget earlier), the start of that
    previous miss's window.  After a stall a node works off its backlog over several events,
    each late by what the stall left: the whole run of misses shares the cause of its first.
    """
    starts = [0.0] * len(misses)
    last: dict[str, tuple[float, float]] = {}  # node -> (deadline, window start) of its last
    order = sorted(range(len(misses)), key=lambda i: (misses[i].node, misses[i].deadline))
    for i in order:
        m = misses[i]
        own = m.deadline - m.budget_s
        prev = last.get(m.node)
        slack = 1e-3 * max(m.budget_s, 1e-6)
        chained = prev is not None and prev[0] >= own - slack
        starts[i] = prev[1] if chained and prev is not None else own
        last[m.node] = (m.deadline, starts[i])
    return starts


def attribute(
    misses: Sequence[Miss],
    gaps: Sequence[Gap],
    *,
    counted: dict[str, int] | None = None,
    probe_ok: bool = True,
) -> Attribution:
    """Attribute ``misses``; ``counted`` (node -> misses it counted) adds the misses a node
    counted beyond the ones it kept, as ``unrecorded``.  Without a probe (``probe_ok``
    False) nothing is called a host stall."""
    by_node: dict[str, dict[str, int]] = {}
    steps: dict[str, int] = {}
    totals = {HOST: 0, OVERRUN: 0, OTHER: 0}
    starts = run_starts(misses)
    for m, since in zip(misses, starts, strict=True):
        kind = classify(m, gaps if probe_ok else (), since=since)
        if not probe_ok and kind == HOST:
            kind = OTHER
        totals[kind] += 1
        node = by_node.setdefault(m.node, {HOST: 0, OVERRUN: 0, OTHER: 0})
        node[kind] += 1
        if kind == OVERRUN:
            key = f"{m.node}: {m.step}"
            steps[key] = steps.get(key, 0) + 1
    kept: dict[str, int] = {}
    for m in misses:
        kept[m.node] = kept.get(m.node, 0) + 1
    unrecorded = 0
    for name, n in (counted or {}).items():
        extra = max(0, n - kept.get(name, 0))
        if extra:
            unrecorded += extra
            by_node.setdefault(name, {HOST: 0, OVERRUN: 0, OTHER: 0})["unrecorded"] = extra
    total = sum(totals.values()) + unrecorded
    return Attribution(
        misses=total,
        host_stalls=totals[HOST],
        bench_overruns=totals[OVERRUN],
        other=totals[OTHER],
        unrecorded=unrecorded,
        by_node=by_node,
        overrun_steps=steps,
        probe_ok=probe_ok,
    )
