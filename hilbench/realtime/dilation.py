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

from hilbench.core.relay import relay_wanted
from hilbench.realtime.attribution import OVERRUN_FRACTION
from hilbench.realtime.probe import StallProbe
from hilbench.scenario.model import Scenario

__all__ = ["LADDER", "NODE_FACTOR", "SAFETY", "Calibration", "calibrate", "choose_dilation"]

SAFETY = 3.0
NODE_FACTOR = 2.0  # a node's period against its core's (frames encoded, decoded, sent)
RELAY_FACTOR = 2.0  # the relay's frame against its measured path (the recorder logs it too)
RELAY_SHARE = 0.5  # the share of one CPU the relay (and the recorder behind it) may take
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
    relay_s_per_s: float | None = None
    """With ``bus.timing``: the relay's CPU seconds per second of bench time (None: none)."""

    def describe(self, ts_s: float) -> str:
        probe = (
            ""
            if self.probe_max_gap_ms is None
            else f", host stalls up to {self.probe_max_gap_ms:.1f} ms"
        )
        relay = (
            ""
            if self.relay_s_per_s is None
            else f", timed-bus relay {self.relay_s_per_s:.2f} s of CPU a bench second"
        )
        return (
            f"clock.dilation auto: {self.dilation:g} (step p99 over {self.periods} periods: "
            f"controller {self.vcu_p99_s * 1e3:.2f} ms, plant {self.plant_p99_s * 1e3:.2f} ms, "
            f"gateway {self.gateway_p99_s * 1e3:.2f} ms, worst {self.worst_s * 1e3:.2f} ms "
            f"against Ts {ts_s * 1e3:g} ms{relay}{probe})"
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
            "relay_cpu_s_per_bench_s": self.relay_s_per_s,
            "relay_factor": RELAY_FACTOR,
            "relay_share": RELAY_SHARE,
        }


def choose_dilation(
    step_p99_s: float, ts_s: float, worst_s: float = 0.0, relay_s_per_s: float = 0.0
) -> float:
    """The smallest ladder value with ``SAFETY x step_p99 <= OVERRUN_FRACTION x Ts x it``,
    ``NODE_FACTOR x worst <= OVERRUN_FRACTION x Ts x it`` and (a timed realtime bus)
    ``RELAY_FACTOR x relay_s_per_s <= RELAY_SHARE x it``."""
    need = max(SAFETY * step_p99_s, NODE_FACTOR * worst_s) / (OVERRUN_FRACTION * ts_s)
    need = max(need, RELAY_FACTOR * relay_s_per_s / RELAY_SHARE)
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
    relay = _relay_cost(scn, base_dir, seconds) if relay_wanted(scn) else None  # timed bus
    return Calibration(
        periods=n - WARMUP,
        vcu_p99_s=p99["vcu"],
        plant_p99_s=p99["plant"],
        gateway_p99_s=p99["gateway"],
        dilation=choose_dilation(max(p99.values()), ts, worst, relay or 0.0),
        probe_max_gap_ms=gap,
        worst_s=worst,
        relay_s_per_s=relay,
    )


def _relay_cost(scn: Scenario, base_dir: Path | None, seconds: float) -> float:
    """CPU seconds the relay of a realtime timed bus spends per second of bench time: the
    scenario's medium and restbus (hilbench.core.relay) carrying the bench's frames of each
    period (state, command, forward, diagnostic, the SBW's reports of each cycle), each frame
    through the relay's own path (packed by the node, unpacked, handed out, sent on a local
    socket as the host-bus send is)."""
    import socket

    import can

    from hilbench.bus.relaywire import pack_record, unpack_record
    from hilbench.core.build import build_codec
    from hilbench.core.network import STATE_FRAMES, STATUS_FRAMES
    from hilbench.core.relay import relay_core

    codec = build_codec(scn, base_dir=base_dir)
    core = relay_core(scn, codec, base_dir)
    db = codec.database

    def msg(name: str) -> can.Message:
        m = db.get_message_by_name(name)
        return can.Message(
            arbitration_id=int(m.frame_id),
            is_extended_id=bool(m.is_extended_frame),
            is_fd=bool(m.is_fd),
            data=bytes(int(m.length)),
        )

    per_period = [msg(n) for n in (*STATE_FRAMES, "VCU_TargetAngle", "SBW_TargetAngle")]
    per_period.append(msg("GW_Diag"))
    per_cycle = [msg("SBW_Arrival"), *(msg(n) for n in STATUS_FRAMES)]
    ts, cycle = scn.ts_s, scn.sbw_cycle_s
    a, b = socket.socketpair(socket.AF_UNIX, socket.SOCK_DGRAM)
    b.setblocking(False)
    c0 = time.thread_time()
    try:
        t, t_cycle, t_end = 0.0, 0.0, max(seconds, 20 * ts)
        while t < t_end:
            for m in per_period:
                core.submit(t, unpack_record(pack_record(m, 2, t)).msg, "SBW")
            while t_cycle < t + ts:
                for m in per_cycle:
                    tc = max(t_cycle, t)
                    core.submit(tc, unpack_record(pack_record(m, 2, tc)).msg, "SBW")
                t_cycle += cycle
            t += ts
            for _t_del, out in core.take_due(t):
                a.send(pack_record(out, 0, t))
                with contextlib.suppress(BlockingIOError):
                    b.recv(128)
    finally:
        a.close()
        b.close()
    return (time.thread_time() - c0) / t_end
