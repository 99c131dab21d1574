"""The 9-cell table of docs/modelling.md ("The default is `scaling: base`") from a sweep of
scenarios/sweeps/adaptive-cells.yaml (run with traces):

    hilbench sweep scenarios/sweeps/adaptive-cells.yaml --out runs/adaptive-cells
    python scripts/adaptive_cells.py runs/adaptive-cells

Per cell: MPC's Np / AMPC's Np range (distinct values) and Nc range, and the mean tracking
error of MPC / AMPC / UM-AMPC in cm (seed 1, Gaussian delay peak 3 Ts)."""

from __future__ import annotations

import csv
import sys
from collections import defaultdict
from pathlib import Path


def _horizons(trace: Path) -> tuple[set[int], set[int]]:
    with trace.open(encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    return {int(float(r["np"])) for r in rows}, {int(float(r["nc"])) for r in rows}


def _span(values: set[int]) -> str:
    lo, hi = min(values), max(values)
    return f"{lo}" if lo == hi else f"{lo}-{hi} ({len(values)})"


def main(sweep: Path) -> int:
    with (sweep / "results.csv").open(encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    cells: dict[tuple[float, float], dict[str, tuple[float, set[int], set[int]]]] = defaultdict(
        dict
    )
    for r in rows:
        nps, ncs = _horizons(sweep / "runs" / f"run-{int(r['index']):04d}" / "trace.csv")
        cells[(float(r["speed_kmh"]), float(r["ts_s"]))][r["controller.kind"]] = (
            100 * float(r["tracking_mean_m"]),
            nps,
            ncs,
        )
    print("| km/h | Ts | MPC Np / AMPC Np (distinct) | AMPC Nc | MPC / AMPC / UM-AMPC mean (cm) |")
    print("| --- | --- | --- | --- | --- |")
    for (kmh, ts), c in sorted(cells.items()):
        m, a, u = c["mpc"], c["ampc"], c["um-ampc"]
        print(
            f"| {kmh:g} | {ts:g} | {_span(m[1])} / {_span(a[1])} | {_span(a[2])} | "
            f"{m[0]:.2f} / {a[0]:.2f} / {u[0]:.2f} |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main(Path(sys.argv[1])))
