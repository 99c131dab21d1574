"""Kernels compiled for a generic CPU against the host's own, side by side (prints figures).

    .venv/bin/python scripts/bench_generic_cpu.py --reps 5

The VM tier compiles numba's kernels for ``NUMBA_CPU_NAME=generic`` (one cache for the host
and the emulated guest that share the tree, docs/vcan-vm.md).  This measures what generic
code costs against the host's own CPU, and so why the product does not default to it:
``hilbench sim`` of the paper's scenario with UM-AMPC (in-process, no files), in a fresh
process per measurement with ``NUMBA_CPU_NAME`` = ``generic`` or ``host`` (numba keeps both in
its cache, keyed by CPU), alternating generic, host, generic, host, ... so both see the same
load; each process runs once to warm up (loads or compiles its kernels) and then times one
run.  Prints the medians (simulated seconds per wall second), the ratio generic / host and
whether the two gave the same metrics (they must: same operations, same order).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

WORKER = r"""
import json, sys, time
from pathlib import Path
from hilbench import kernels
from hilbench.scenario import load_scenario
from hilbench.sim.runner import simulate
path = Path(sys.argv[1])
scn = load_scenario(path, overrides={"seed": 1})
simulate(scn, base_dir=path.parent, include_timing=False)  # warm-up: load or compile
t = time.perf_counter()
r = simulate(scn, base_dir=path.parent, include_timing=False)
wall = time.perf_counter() - t
m = r.metrics["tracking_error_m"]
out = {"speed": r.steps * scn.ts_s / wall, "kernels": kernels.kind(), "mean": m["mean"]}
print(json.dumps(out))
"""


def _one(cpu: str) -> dict[str, object]:
    env = dict(os.environ, NUMBA_CPU_NAME=cpu, PYTHONPATH=str(ROOT))
    scn = ROOT / "scenarios" / "paper-dlc-120-um-ampc.yaml"
    out = subprocess.run(
        [sys.executable, "-c", WORKER, str(scn)],
        env=env,
        capture_output=True,
        text=True,
        check=False,
    )
    if out.returncode != 0:
        raise SystemExit(f"NUMBA_CPU_NAME={cpu} failed:\n{out.stderr[-2000:]}")
    data: dict[str, object] = json.loads(out.stdout.strip().splitlines()[-1])
    return data


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--reps", type=int, default=5)
    args = ap.parse_args()
    print(f"load before: {os.getloadavg()}")
    got: dict[str, list[dict[str, object]]] = {"generic": [], "host": []}
    for _ in range(args.reps):
        for cpu, runs in got.items():
            runs.append(_one(cpu))
    med = {c: statistics.median(float(str(r["speed"])) for r in rs) for c, rs in got.items()}
    same = {str(r["mean"]) for rs in got.values() for r in rs}
    print(
        f"sim paper-dlc-120-um-ampc ({got['generic'][0]['kernels']}), median of {args.reps}: "
        f"generic {med['generic']:.1f}x real time, host {med['host']:.1f}x; "
        f"generic / host = {med['generic'] / med['host']:.3f}; "
        f"tracking mean {'the same' if len(same) == 1 else 'DIFFERS: ' + ', '.join(sorted(same))}"
    )
    print(f"load after: {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
