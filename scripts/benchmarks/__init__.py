"""The benchmarks (docs/benchmarks.md): the controllers' step time and do-mpc as a reference
(``replay``, ``profile``, ``controllers``, ``dompc*``), the bus and the realtime loop (``bus``),
the plants (``plants``) and the experiment executors (``experiments``).

Each has a thin entry point, ``scripts/bench_<name>.py``; run those (the package is found
beside them, in scripts/).
"""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
