"""Benchmark the CAN bench: lockstep throughput and realtime timing.

The entry point of ``scripts/benchmarks/bus.py`` (its docstring: the method and the options;
results: docs/benchmarks.md)::

    .venv/bin/python scripts/bench_bus.py --part lockstep --reps 5
"""

from __future__ import annotations

from benchmarks.bus import main

if __name__ == "__main__":
    main()
