"""Value types of the delay path: commands, SBW latches, and the reports the VCU gets back."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["ArrivalReport", "Command", "DelayFeedback", "Latch", "LatchReport"]


@dataclass(frozen=True, slots=True)
class Command:
    """One target front-wheel-angle command as sent by the VCU.

    ``seq`` counts commands from 0 (unbounded here; the bus codec wraps it), ``value`` is the
    target front-wheel angle in rad, ``sent_s`` the VCU's send timestamp in s.
    """

    seq: int
    value: float
    sent_s: float


@dataclass(frozen=True, slots=True)
class Latch:
    """What the SBW did at one of its cycle starts.

    ``applied`` is the command the SBW applies for the whole cycle that starts at ``at_s``
    (``None`` before any command has arrived); ``arrived_s`` the time it reached the mailbox;
    ``fresh`` is true when a frame newer than the previous cycle's was taken; ``overwritten``
    lists the frames that reached the mailbox since the previous cycle start and were
    discarded without ever being applied (the paper's Fig. 2).
    """

    at_s: float
    applied: Command | None
    arrived_s: float | None
    fresh: bool
    overwritten: tuple[Command, ...] = ()


@dataclass(frozen=True, slots=True)
class ArrivalReport:
    """SBW -> VCU: a command reached the SBW mailbox (one report per received command)."""

    seq: int
    sent_s: float
    arrived_s: float


@dataclass(frozen=True, slots=True)
class LatchReport:
    """SBW -> VCU: what the SBW latched at one cycle start (one report per SBW cycle)."""

    latched_s: float
    seq: int | None
    sent_s: float | None
    arrived_s: float | None


@dataclass(frozen=True, slots=True)
class DelayFeedback:
    """Everything the VCU has learnt about its past commands since its previous step.

    This is exactly what the SBW status frames carry on the bus; no controller ever sees the
    gateway's ground truth.
    """

    arrivals: tuple[ArrivalReport, ...] = ()
    latches: tuple[LatchReport, ...] = ()
