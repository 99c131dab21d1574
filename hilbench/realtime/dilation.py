"""``clock.dilation: auto``: measure the host, pick the smallest dilation that fits the bench.

A realtime node overruns when its own step needs more CPU than :data:`OVERRUN_FRACTION` of
the wall time the design gives it (``Ts x dilation``).  Before the nodes start, the launcher
runs the scenario's own cores (controller, gateway, SBW + plant) for a calibration stretch in
this process, takes the p99 of each step's thread CPU time per period, and multiplies it by
:data:`SAFETY` (a node also encodes, decodes and sends frames: measured, a node's period costs
about twice its core's; the rest is margin for a noisy host).  The dilation is the smallest
value of :data:`LADDER` that keeps ``SAFETY x p99 <= OVERRUN_FRACTION x Ts x dilation`` for the
most expensive step, and also ``NODE_FACTOR x worst`` within it, ``worst`` the dearest single
period of the calibration *including* its warm-up: a single overrun counts, and a node's first
periods (a new QP shape, cold caches) are its dearest (measured in the VM: dilation 12 from the
p99 alone, then one overrun in the run); a stall probe runs meanwhile, and its figures are
reported beside the choice (stalls are the host's and are attributed as such, so they do not
raise the dilation).
"""

from __future__ import annotations

import contextlib
import math
import time
from dataclasses import dataclass
from pathlib import Path

from hilbench.realtime.attribution import OVERRUN_FRACTION
from hilbench.realtime.probe import StallProbe
from hilbench.scenario.model import Scenario

__all__ = ["LADDER", "NODE_FACTOR", "SAFETY", "Calibration", "calibrate", "choose_dilation"]

SAFETY = 3.0
NODE_FACTOR = 2.0  # a node's period against its core's (frames encoded, decoded, sent)
LADDER = (1, 1.5, 2, 3, 4, 5, 6, 8, 10, 12, 15, 20, 25, 30, 40, 50, 60, 80, 100, 150, 200,
          300, 400, 500, 700, 1000)  # fmt: skip
WARMUP = 10


@dataclass(frozen=True)
class Calibration:
    """What the calibration measured (s of thread CPU time per period) and what it chose."""

    periods: int
    vcu_p99_s: float
    plant_p99_s: float
    gateway_p99_s: float
    dilation: float
    probe_max_gap_ms: float | None
    worst_s: float = 0.0  # the dearest period of any step, warm-up included

    def describe(self, ts_s: float) -> str:
        probe = (
            ""
            if self.probe_max_gap_ms is None
            else f", host stalls up to {self.probe_max_gap_ms:.1f} ms"
        )
        return (
            f"clock.dilation auto: {self.dilation:g} (step p99 over {self.periods} periods: "
            f"controller {self.vcu_p99_s * 1e3:.2f} ms, plant {self.plant_p99_s * 1e3:.2f} ms, "
            f"gateway {self.gateway_p99_s * 1e3:.2f} ms, worst {self.worst_s * 1e3:.2f} ms "
            f"against Ts {ts_s * 1e3:g} ms{probe})"
        )

    def as_dict(self) -> dict[str, object]:
        return {
            "chosen": self.dilation,
            "periods": self.periods,
            "vcu_step_p99_ms": self.vcu_p99_s * 1e3,
            "plant_step_p99_ms": self.plant_p99_s * 1e3,
            "gateway_step_p99_ms": self.gateway_p99_s * 1e3,
            "worst_step_ms": self.worst_s * 1e3,
            "probe_max_gap_ms": self.probe_max_gap_ms,
            "safety": SAFETY,
            "node_factor": NODE_FACTOR,
        }


def choose_dilation(step_p99_s: float, ts_s: float, worst_s: float = 0.0) -> float:
    """The smallest ladder value with ``SAFETY x step_p99 <= OVERRUN_FRACTION x Ts x it`` and
    ``NODE_FACTOR x worst <= OVERRUN_FRACTION x Ts x it``."""
    need = max(SAFETY * step_p99_s, NODE_FACTOR * worst_s) / (OVERRUN_FRACTION * ts_s)
    for value in LADDER:
        if value >= need:
            return float(value)
    return float(LADDER[-1])


def _p99(xs: list[float]) -> float:
    if not xs:
        return 0.0
    s = sorted(xs)
    return s[min(len(s) - 1, math.ceil(0.99 * len(s)) - 1)]


def calibrate(
    scn: Scenario,
    *,
    base_dir: Path | None,
    probe_dir: Path | None = None,
    seconds: float = 2.0,
) -> Calibration:
    """Run the scenario's cores for ``seconds`` of simulated time (at least 30 periods after
    :data:`WARMUP`) and choose the dilation; with ``probe_dir`` a stall probe runs meanwhile
    (its files go there)."""
    from hilbench.bus.e2e import COUNTER_MODULO
    from hilbench.core.build import build_bench
    from hilbench.core.cores import sendable

    bench = build_bench(scn, base_dir=base_dir)
    vcu, gw, sbw = bench.vcu, bench.gateway, bench.sbw
    ts = scn.ts_s
    n = WARMUP + max(30, math.ceil(seconds / ts))
    cost: dict[str, list[float]] = {"vcu": [], "plant": [], "gateway": []}
    probe = StallProbe(probe_dir) if probe_dir is not None else None
    worst = 0.0
    with (
        contextlib.closing(sbw.plant),  # an FMU plant frees its instance
        probe.running() if probe is not None else contextlib.nullcontext(),
    ):
        for k in range(n):
            c0 = time.thread_time()
            cmd, _out = vcu.step(sbw.state)
            if not sendable(cmd.value):
                cmd = vcu.fallback(cmd)
            c1 = time.thread_time()
            gw.decide(cmd)
            fwd = gw.release_before((k + 1) * ts)
            c2 = time.thread_time()
            for f in fwd:
                sbw.receive(
                    f.cmd, f.release_s, alive=f.cmd.seq % COUNTER_MODULO, crc_ok=not f.corrupted
                )
            for ev in sbw.advance((k + 1) * ts):
                for a in ev.arrivals:
                    vcu.on_arrival(a)
                vcu.on_latch(ev.report)
            c3 = time.thread_time()
            worst = max(worst, c1 - c0, c2 - c1, c3 - c2)
            if k >= WARMUP:
                cost["vcu"].append(c1 - c0)
                cost["gateway"].append(c2 - c1)
                cost["plant"].append(c3 - c2)
    p99 = {name: _p99(xs) for name, xs in cost.items()}
    gap = None
    if probe is not None and probe.report.ok:
        gap = max(((g.end - g.start) * 1e3 for g in probe.report.gaps), default=0.0)
    return Calibration(
        periods=n - WARMUP,
        vcu_p99_s=p99["vcu"],
        plant_p99_s=p99["plant"],
        gateway_p99_s=p99["gateway"],
        dilation=choose_dilation(max(p99.values()), ts, worst),
        probe_max_gap_ms=gap,
        worst_s=worst,
    )
