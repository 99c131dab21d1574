"""Scaling benchmark of the experiment executors: runs per minute with 1 and 2 workers.

The entry point of ``scripts/benchmarks/experiments.py`` (its docstring: the method and the options;
results: docs/benchmarks.md)::

    .venv/bin/python scripts/bench_experiments.py --seeds 6
"""

from __future__ import annotations

from benchmarks.experiments import main

if __name__ == "__main__":
    main()
