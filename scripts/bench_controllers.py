"""Controller step-time benchmark: MPC and UM-AMPC on recorded closed-loop inputs.

The entry point of ``scripts/benchmarks/controllers.py`` (its docstring: the method and the options;
results: docs/benchmarks.md)::

    .venv/bin/python scripts/bench_controllers.py --json bench.json
"""

from __future__ import annotations

import sys

from benchmarks.controllers import main

if __name__ == "__main__":
    sys.exit(main())
