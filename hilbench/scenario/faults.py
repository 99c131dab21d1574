"""The faults section: loss, bursts, duplicates, reordering, corruption and outages."""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from hilbench.scenario.fields import Frozen, Prob

__all__ = [
    "CorruptConfig",
    "DuplicateConfig",
    "FaultsConfig",
    "GilbertElliottConfig",
    "LossConfig",
    "OutageConfig",
    "ReorderConfig",
]


class LossConfig(Frozen):
    """Bernoulli loss (netem ``loss p``): each command is dropped with probability ``p``."""

    p: Prob = 0.0


class GilbertElliottConfig(Frozen):
    """Gilbert-Elliott burst loss (netem ``loss gemodel p r 1-h 1-k``), one step per command.

    A two-state Markov chain (good, bad) moves first (good -> bad with ``p_good_to_bad``,
    bad -> good with ``p_bad_to_good``); the command is then lost with ``loss_in_good`` or
    ``loss_in_bad`` of the new state.  It starts good.
    """

    p_good_to_bad: Prob = 0.0
    p_bad_to_good: Prob = 1.0
    loss_in_good: Prob = 0.0
    loss_in_bad: Prob = 1.0


class DuplicateConfig(Frozen):
    """Duplication (netem ``duplicate p``): a second copy is forwarded right after the first."""

    p: Prob = 0.0


class ReorderConfig(Frozen):
    """Reordering: with probability ``p`` a command is held ``extra_delay_s`` longer."""

    p: Prob = 0.0
    extra_delay_s: Annotated[float, Field(ge=0, le=10)] = 0.0


class CorruptConfig(Frozen):
    """Corruption (netem ``corrupt p``): ``bits`` distinct payload bits of a copy flipped.

    Patterns the CRC8 could not detect (possible from 3 bits on) are redrawn, so every
    corrupted frame is detectably corrupt (docs/faults.md).
    """

    p: Prob = 0.0
    bits: Annotated[int, Field(ge=1, le=32)] = 1


class OutageConfig(Frozen):
    """A link outage: no command whose release falls in [start_s, start_s + duration_s)."""

    start_s: Annotated[float, Field(ge=0, le=3600)] = 0.0
    duration_s: Annotated[float, Field(ge=0, le=3600)] = 0.0


class FaultsConfig(Frozen):
    """Gateway fault injection on the command path (netem vocabulary, docs/faults.md).

    Every fault is off unless given.  Draws come from the scenario seed's own ``faults``
    stream, so the delays stay those of the fault-free run; ``hilbench sim`` and the bench
    inject identically.
    """

    loss: LossConfig | None = None
    gilbert_elliott: GilbertElliottConfig | None = None
    duplicate: DuplicateConfig | None = None
    reorder: ReorderConfig | None = None
    corrupt: CorruptConfig | None = None
    outages: list[OutageConfig] = Field(
        default_factory=list,
        description="List of {start_s, duration_s} windows [s] in which nothing is forwarded.",
    )

    @property
    def active(self) -> bool:
        """True when any fault is configured."""
        return any(
            x is not None
            for x in (self.loss, self.gilbert_elliott, self.duplicate, self.reorder, self.corrupt)
        ) or bool(self.outages)
