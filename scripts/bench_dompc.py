"""do-mpc (CasADi + IPOPT) as a reference for hilbench's linear MPC: same problem, same states.

The entry point of ``scripts/benchmarks/dompc.py`` (its docstring: the method and the options;
results: docs/benchmarks.md)::

    .venv/bin/python scripts/bench_dompc.py --json dompc.json
"""

from __future__ import annotations

import sys

from benchmarks.dompc import main

if __name__ == "__main__":
    sys.exit(main())
