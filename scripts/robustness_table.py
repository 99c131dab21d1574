"""Tabulate the robustness study (docs/results/robustness.md) from two sweep result files.

    python scripts/robustness_table.py NODELAY/results.csv DELAYED/results.csv > table.md

Without delay: mean tracking error of each controller in each cell (one deterministic run) and
whether it is within 5 cm.  With Gaussian delay peak 3 Ts: mean tracking error over the seeds
with a 95 % t interval, and UM-AMPC's (and the others') change against MPC paired by seed
(``hilbench.experiments.stats.paired_percent``); "holds" when the whole interval is below 0.
Every cell of the files is printed.
"""

from __future__ import annotations

import csv
import sys
from collections import defaultdict
from pathlib import Path

from hilbench.experiments.stats import paired_percent, t_interval

CELL = ("speed_kmh", "ts_s", "vehicle.mu", "vehicle.mass_kg")
KINDS = ("mpc", "ampc", "um-ampc", "delay-predictor")
LIMIT_M = 0.05


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def _cell(r: dict[str, str]) -> tuple[float, ...]:
    return tuple(float(r[k]) for k in CELL)


def _label(c: tuple[float, ...]) -> str:
    v, ts, mu, m = c
    return f"{v:g} km/h, Ts {ts:g} s, mu {mu:g}, {m:g} kg"


def _mean(r: dict[str, str]) -> float:
    text = r["tracking_mean_m"]
    return float(text) if text not in ("", "nan", "None") else float("nan")


def nodelay(rows: list[dict[str, str]]) -> list[str]:
    """One column per controller in the file (the predictive ones first, then any other, e.g.
    the textbook baselines); a value over 5 cm is bold; the last columns say whether the
    predictive controllers all stay within 5 cm and which others do not."""
    by: dict[tuple[float, ...], dict[str, float]] = defaultdict(dict)
    for r in rows:
        by[_cell(r)][r["controller.kind"]] = _mean(r)
    seen = {k for d in by.values() for k in d}
    kinds = [k for k in KINDS if k in seen] + sorted(seen - set(KINDS))
    others = [k for k in kinds if k not in KINDS]
    out = [
        "| cell | "
        + " | ".join(kinds)
        + " | predictive all within 5 cm |"
        + (" others over 5 cm |" if others else ""),
        "| --- | " + " | ".join("---" for _ in kinds) + " | --- |" + (" --- |" if others else ""),
    ]

    def fmt(v: float) -> str:
        text = f"{v * 100:.2f} cm"
        return text if v < LIMIT_M else f"**{text}**"

    for c, d in by.items():
        vals = [d.get(k, float("nan")) for k in kinds]
        ok = all(d.get(k, float("nan")) < LIMIT_M for k in KINDS if k in seen)
        line = f"| {_label(c)} | " + " | ".join(fmt(v) for v in vals)
        line += f" | {'yes' if ok else '**no**'} |"
        if others:
            over = [k for k in others if not d.get(k, float("nan")) < LIMIT_M]
            line += f" {', '.join(over) if over else 'none'} |"
        out.append(line)
    return out


def delayed(rows: list[dict[str, str]]) -> list[str]:
    by: dict[tuple[float, ...], dict[str, dict[int, float]]] = defaultdict(
        lambda: defaultdict(dict)
    )
    for r in rows:
        by[_cell(r)][r["controller.kind"]][int(r["seed"])] = _mean(r)
    out = [
        "| cell | n | MPC mean (cm) | UM-AMPC mean (cm) | "
        + " | ".join(f"{k} vs MPC (%)" for k in KINDS[1:])
        + " | UM-AMPC better than MPC |",
        "| --- | --- | --- | --- | " + " | ".join("---" for _ in KINDS[1:]) + " | --- |",
    ]
    for c, d in by.items():
        seeds = sorted(d["mpc"])
        base = [d["mpc"][s] for s in seeds]
        ci = t_interval(base)
        cols = []
        verdict = ""
        for k in KINDS[1:]:
            p = paired_percent([d[k].get(s) for s in seeds], base)
            hw = p.half_width
            cols.append(f"{p.mean:+.1f} ± {hw:.1f}" if hw is not None else f"{p.mean:+.1f}")
            if k == "um-ampc":
                if p.hi is not None and p.hi < 0:
                    verdict = "yes"
                elif p.lo is not None and p.lo > 0:
                    verdict = "**no (worse)**"
                else:
                    verdict = "not shown (CI spans 0)"
        um = t_interval([d["um-ampc"][s] for s in seeds])
        means = " | ".join(
            f"{i.mean * 100:.2f}" + (f" ± {i.half_width * 100:.2f}" if i.half_width else "")
            for i in (ci, um)
        )
        out.append(
            f"| {_label(c)} | {len(seeds)} | {means} | " + " | ".join(cols) + f" | {verdict} |"
        )
    return out


def main() -> None:
    nd, dl = (Path(a) for a in sys.argv[1:3])
    print("\n".join(["### Without delay", "", *nodelay(_rows(nd)), ""]))
    print("\n".join(["### Gaussian delay, peak 3 Ts", "", *delayed(_rows(dl))]))


if __name__ == "__main__":
    main()
