"""Per-period cost of each plant kind, and the integration step of ``commonroad-mb``.

The entry point of ``scripts/benchmarks/plants.py`` (its docstring: the method and the options;
results: docs/benchmarks.md)::

    .venv/bin/python scripts/bench_plants.py --periods 200
"""

from __future__ import annotations

from benchmarks.plants import main

if __name__ == "__main__":
    main()
