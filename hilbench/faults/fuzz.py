"""A seeded CAN fuzzer: random classic frames at a fixed gap, like can-utils' ``cangen``.

``Fuzzer`` sends what ``cangen vcan0 -g 1 -I r -L r -D r`` sends -- a random 11-bit ID in
0..0x7FF (ours included), a random length 0..8 and random data, one frame per ``gap_s``
(1 ms) -- from a seeded generator, so a run can be repeated and its frames found again in
the log.  Every frame it sends can be written to a ``candump -L`` log of its own.

Run it beside a bench (tests use it so; the vcan tier can swap in the real ``cangen``)::

    python -m hilbench.faults.fuzz --interface udp-netns --channel vcan0 --seed 7 \\
        --log fuzz.log --duration 5

It stops after ``--duration`` seconds or on SIGTERM/SIGINT.
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from types import FrameType

import can
import numpy as np

from hilbench.bus.factory import INTERFACES, open_bus
from hilbench.bus.log import CandumpLogWriter
from hilbench.errors import ConfigError, HilbenchError

__all__ = ["Fuzzer", "fuzzing", "main"]

MAX_ID = 0x7FF


class Fuzzer:
    """Random classic frames (ID 0..``max_id``, length 0..``max_len``, random bytes).

    ``frame()`` gives the next frame of the seeded sequence; :meth:`run` sends them every
    ``gap_s`` until stopped.  ``sent`` counts the frames sent; ``log`` (if given) gets each.
    """

    def __init__(
        self,
        bus: can.BusABC | None,
        *,
        seed: int = 0,
        gap_s: float = 0.001,
        max_id: int = MAX_ID,
        max_len: int = 8,
        log: CandumpLogWriter | None = None,
    ) -> None:
        if not 0 <= max_id <= MAX_ID:
            raise ConfigError(f"fuzz: max_id must be in 0..0x7FF, got {max_id:#x}")
        if not 0 <= max_len <= 8:
            raise ConfigError(f"fuzz: max_len must be in 0..8, got {max_len}")
        if not gap_s > 0:
            raise ConfigError(f"fuzz: gap must be > 0 s, got {gap_s}")
        self.bus = bus
        self.gap_s = gap_s
        self.max_id = max_id
        self.max_len = max_len
        self.log = log
        self._rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([seed, 0xF022])))
        self.sent = 0
        self.errors = 0

    def frame(self) -> can.Message:
        """The next random frame (``-I r -L r -D r``)."""
        ident = int(self._rng.integers(0, self.max_id + 1))
        n = int(self._rng.integers(0, self.max_len + 1))
        data = self._rng.integers(0, 256, size=n, dtype=np.uint8).tobytes()
        return can.Message(arbitration_id=ident, is_extended_id=False, dlc=n, data=data)

    def run(self, stop: threading.Event, duration_s: float | None = None) -> int:
        """Send a frame every ``gap_s`` until ``stop`` is set (or ``duration_s`` passed)."""
        if self.bus is None:
            raise ConfigError("fuzz: no bus to send on")
        start = time.monotonic()
        nxt = start
        while not stop.is_set():
            now = time.monotonic()
            if duration_s is not None and now - start >= duration_s:
                break
            if nxt > now:
                time.sleep(nxt - now)
            nxt = max(nxt + self.gap_s, time.monotonic() - 10 * self.gap_s)
            msg = self.frame()
            try:
                self.bus.send(msg)
            except can.CanError:
                self.errors += 1
                continue
            self.sent += 1
            if self.log is not None:
                self.log.on_message_received(msg)
        return self.sent


@contextlib.contextmanager
def fuzzing(
    bus: can.BusABC, *, seed: int = 0, gap_s: float = 0.001, log_path: Path | None = None
) -> Iterator[Fuzzer]:
    """Fuzz ``bus`` from a thread while the block runs (the log, if any, is closed after)."""
    stop = threading.Event()
    with contextlib.ExitStack() as stack:
        log = None
        if log_path is not None:
            log = stack.enter_context(
                CandumpLogWriter(log_path, clock=time.time, epoch_s=0, flush_every=64)
            )
        fuzzer = Fuzzer(bus, seed=seed, gap_s=gap_s, log=log)
        thread = threading.Thread(target=fuzzer.run, args=(stop,), name="hilbench-fuzz")
        thread.start()
        try:
            yield fuzzer
        finally:
            stop.set()
            thread.join()


def main(argv: list[str] | None = None) -> int:
    """``python -m hilbench.faults.fuzz``: fuzz a bus until the duration ends or a signal."""
    ap = argparse.ArgumentParser(prog="python -m hilbench.faults.fuzz", description=__doc__)
    ap.add_argument("--interface", "-i", choices=INTERFACES, default="udp-netns")
    ap.add_argument("--channel", "-c", default="vcan0")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--gap-ms", type=float, default=1.0, help="gap between frames (cangen -g)")
    ap.add_argument("--duration", type=float, default=None, help="seconds (default: until signal)")
    ap.add_argument("--log", type=Path, default=None, help="candump -L log of the frames sent")
    args = ap.parse_args(argv)
    stop = threading.Event()

    def on_signal(_signum: int, _frame: FrameType | None) -> None:
        stop.set()

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    try:
        bus = open_bus(args.interface, args.channel)
    except HilbenchError as exc:
        ap.exit(2, f"fuzz: {exc}\n")
    try:
        with contextlib.ExitStack() as stack:
            log = None
            if args.log is not None:
                log = stack.enter_context(
                    CandumpLogWriter(args.log, args.channel, clock=time.time, epoch_s=0)
                )
            fuzzer = Fuzzer(bus, seed=args.seed, gap_s=args.gap_ms * 1e-3, log=log)
            fuzzer.run(stop, args.duration)
    finally:
        bus.shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
