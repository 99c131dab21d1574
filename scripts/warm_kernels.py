#!/usr/bin/env python3
"""Fill numba's cache with every compiled kernel the bench's built-in nodes run.

scripts/test.sh runs this on the host before the tiers, twice: for this CPU (the host tier's
tests then load instead of compiling under their timeouts) and with ``NUMBA_CPU_NAME=generic``
for the VM guest, whose emulated CPU is not the host's (scripts/vm/run.py sets the same
variable in the guest): numba keys a cached kernel by the CPU it was compiled for, so without
a shared CPU name every node process of the guest compiled the kernels again, minutes of CPU
under emulation.  The guest loads what the host compiled (the repository is the guest's
read-write tree, the cache is next to the modules: ``__pycache__/*.nbi``).
docs/vcan-vm.md, "Compiled kernels".

Prints one line: the kernels' state and how long the warm-up took.  A pure-Python install
(no numba, or ``HILBENCH_KERNELS=python``) has nothing to warm and says so.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from hilbench import kernels  # noqa: E402
from hilbench.core.build import build_codec, warm_up_sbw, warm_up_vcu  # noqa: E402
from hilbench.scenario import load_scenario  # noqa: E402

#: every built-in controller whose step runs compiled kernels, on the paper's scenario
KINDS = ("mpc", "ampc", "um-ampc", "delay-predictor")


def main() -> int:
    if not kernels.enabled():
        print(f"warm_kernels: kernels {kernels.kind()}: nothing to compile")
        return 0
    t0 = time.monotonic()
    paper = ROOT / "scenarios" / "paper-dlc-120.yaml"
    for kind in KINDS:
        scn = load_scenario(paper, overrides={"controller.kind": kind})
        warm_up_vcu(scn)
    scn = load_scenario(paper)
    warm_up_sbw(scn, build_codec(scn, base_dir=paper.parent), base_dir=paper.parent)
    cpu = os.environ.get("NUMBA_CPU_NAME", "host")
    print(
        f"warm_kernels: {kernels.kind()} (NUMBA_CPU_NAME {cpu}) cached in "
        f"{time.monotonic() - t0:.1f} s"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
