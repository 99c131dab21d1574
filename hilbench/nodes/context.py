"""What the launcher's two ways of running a bench (threads, processes) share."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from contextlib import AbstractContextManager
from dataclasses import dataclass, field
from pathlib import Path

from hilbench.constants import ROLES

__all__ = [
    "ROLES",
    "STOP_GRACE_S",
    "STOP_ORDER",
    "BenchContext",
    "Outcome",
    "Progress",
    "Sidecar",
    "bench_roles",
]

#: Shutdown order: the senders first, the plant (clock master) next, the recorder last.
STOP_ORDER = (("vcu", "gateway"), ("plant",), ("recorder",))
STOP_GRACE_S = 2.0
"""How long a node gets to stop after SIGTERM (or its stop event) before SIGKILL, s."""
Progress = Callable[[int, int], None]


def bench_roles(external: Sequence[str] = ()) -> tuple[str, ...]:
    """The roles the bench starts itself: :data:`ROLES` minus the ``external`` ones."""
    return tuple(r for r in ROLES if r not in external)


@dataclass(frozen=True)
class BenchContext:
    """What a sidecar (e.g. a fuzzer) needs to join a running bench's bus.

    ``channel`` is the bus channel as the nodes opened it (the generated name on
    ``virtual``); ``prefix`` is the argv prefix that puts a process into the bench's network
    namespace (``udp-netns``; empty otherwise); ``pids`` the node processes (tests of
    process faults signal them).
    """

    interface: str
    channel: str
    prefix: tuple[str, ...]
    out_dir: Path
    pids: dict[str, int] = field(default_factory=dict)
    """Process id of each node (processes only; empty on ``virtual``)."""


Sidecar = Callable[[BenchContext], AbstractContextManager[object]]
"""Entered once every node is up and before the run starts; left when the run ends."""


@dataclass
class Outcome:
    """How a run ended: started at all, the first failure (naming the node), interrupted."""

    started: bool = False
    failure: str | None = None
    interrupted: bool = False

    def fail(self, why: str) -> None:
        """Record ``why`` unless a failure is recorded already (the first one names it)."""
        if self.failure is None:
            self.failure = why
