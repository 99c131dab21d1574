"""A minimal periodic restbus source for the tests: the RestbusSource protocol alone, not
hilbench.network.periodic (whose sources take the medium's template path), so the tests that use
it run the generic path of NetworkCore.offer_until."""

from __future__ import annotations

from collections.abc import Iterator

from hilbench.network.framelen import frame_bits
from hilbench.network.types import WireFrame

PAYLOAD = bytes(range(1, 9))


class PeriodicLoad:
    """``n`` messages 0x600.. of 8 bytes, one sender each, one period for all, staggered
    phases, together ``load`` of a bus at ``bitrate``."""

    def __init__(self, load: float, bitrate: float, n: int = 20, id0: int = 0x600) -> None:
        self.name = "periodic"
        self.load = load
        bits = [frame_bits(id0 + i, PAYLOAD)[0] for i in range(n)]
        self.period = sum(bits) / bitrate / load
        self._ids = [id0 + i for i in range(n)]
        self._next = [i * self.period / n for i in range(n)]

    def frames_until(self, t_end: float) -> Iterator[WireFrame]:
        out = []
        for i, ident in enumerate(self._ids):
            t = self._next[i]
            while t <= t_end:
                out.append(
                    WireFrame(t_queued=t, sender=f"rb{i}", arbitration_id=ident, data=PAYLOAD)
                )
                t += self.period
            self._next[i] = t
        out.sort(key=lambda f: f.t_queued)
        return iter(out)
