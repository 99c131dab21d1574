"""The gateway's fault injector: what happens to one command on its way to the SBW.

Pure and seeded (its own random stream, ``hilbench.core.seeds.stream(seed, "faults")``), used
by :class:`hilbench.core.cores.GatewayCore`, so ``hilbench sim`` and the bench inject the
same faults into the same commands.  Per command, in this order (docs/faults.md):

1. ``reorder``: with probability p the delay grows by ``extra_delay_s`` (GW_Diag
   EXTRA_DELAY), so the command arrives after later ones;
2. the release time is the send time plus the delay; ``outages``: a release inside an
   outage window drops the command (OUTAGE);
3. ``loss``: dropped with probability p (DROP);
4. ``gilbert_elliott``: the two-state channel steps once per command, as netem's
   ``loss gemodel``: with the state s at this command, the transition is drawn, then the
   loss with s's loss probability (BURST_DROP);
5. ``duplicate``: with probability p a second copy follows the first at the same release
   time (DUPLICATE);
6. ``corrupt``: each copy independently, with probability p, gets ``bits`` flipped bits
   that the CRC detects (CORRUPT, one per corrupted copy).

Only the first drop reason applies (a dropped command is not dropped again), but every
enabled fault draws its random numbers for every command, so one fault's outcome does not
shift another's draws.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hilbench.bus.messages import GwFault
from hilbench.faults.corrupt import draw_flips
from hilbench.faults.kinds import GATEWAY_FAULT_KINDS, kind_of_code
from hilbench.scenario.model import FaultsConfig

__all__ = ["CopyPlan", "FaultInjector", "FaultPlan"]

_US = 1e-6


def _us(t: float) -> float:
    """``t`` rounded to whole microseconds (the resolution of every stamp on the bus)."""
    return round(t / _US) * _US


@dataclass(frozen=True, slots=True)
class CopyPlan:
    """One frame the gateway forwards: its bit flips (empty: intact)."""

    flips: tuple[int, ...] = ()

    @property
    def corrupted(self) -> bool:
        return bool(self.flips)


@dataclass(frozen=True, slots=True)
class FaultPlan:
    """What the gateway does with one command: total delay, faults, copies (none: dropped)."""

    delay_s: float
    faults: tuple[GwFault, ...] = ()
    copies: tuple[CopyPlan, ...] = (CopyPlan(),)


@dataclass
class FaultInjector:
    """Draws the :class:`FaultPlan` of each command (see the module docstring).

    ``frame_bytes`` and ``crc_byte``: the layout of the forwarded frame (SBW_TargetAngle) in
    which corruption flips bits.  ``injected`` counts the faults by kind.
    """

    config: FaultsConfig
    rng: np.random.Generator
    frame_bytes: int = 12
    crc_byte: int = 11
    bad_state: bool = False
    injected: dict[str, int] = field(default_factory=lambda: dict.fromkeys(GATEWAY_FAULT_KINDS, 0))

    def plan(self, sent_s: float, delay_s: float) -> FaultPlan:
        """The plan of a command sent at ``sent_s`` with the drawn delay ``delay_s`` (s)."""
        cfg, rng = self.config, self.rng
        faults: list[GwFault] = []
        if cfg.reorder is not None and rng.random() < cfg.reorder.p:
            delay_s = _us(delay_s + cfg.reorder.extra_delay_s)
            faults.append(GwFault.EXTRA_DELAY)
        release = sent_s + delay_s
        dropped: GwFault | None = None
        if any(o.start_s <= release < o.start_s + o.duration_s for o in cfg.outages):
            dropped = GwFault.OUTAGE
        if cfg.loss is not None and rng.random() < cfg.loss.p and dropped is None:
            dropped = GwFault.DROP
        if cfg.gilbert_elliott is not None:
            ge = cfg.gilbert_elliott
            was_bad = self.bad_state
            u_move, u_loss = rng.random(), rng.random()
            self.bad_state = (
                (u_move >= ge.p_bad_to_good) if was_bad else (u_move < ge.p_good_to_bad)
            )
            if u_loss < (ge.loss_in_bad if was_bad else ge.loss_in_good) and dropped is None:
                dropped = GwFault.BURST_DROP
        n_copies = 1
        if cfg.duplicate is not None and rng.random() < cfg.duplicate.p:
            n_copies = 2
        corrupt_u = [rng.random() for _ in range(2)] if cfg.corrupt is not None else []
        if dropped is not None:
            faults.append(dropped)
            return self._count(FaultPlan(delay_s=delay_s, faults=tuple(faults), copies=()))
        if n_copies == 2:
            faults.append(GwFault.DUPLICATE)
        copies = []
        for i in range(n_copies):
            flips: tuple[int, ...] = ()
            if cfg.corrupt is not None and corrupt_u[i] < cfg.corrupt.p:
                flips = draw_flips(rng, self.frame_bytes, self.crc_byte, cfg.corrupt.bits)
                faults.append(GwFault.CORRUPT)
            copies.append(CopyPlan(flips))
        return self._count(FaultPlan(delay_s=delay_s, faults=tuple(faults), copies=tuple(copies)))

    def _count(self, plan: FaultPlan) -> FaultPlan:
        for code in plan.faults:
            kind = kind_of_code(code)
            if kind is not None:
                self.injected[kind] += 1
        return plan
