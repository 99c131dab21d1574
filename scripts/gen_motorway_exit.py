"""Write scenarios/paths/motorway-exit.csv: a motorway exit as x,y waypoints (2 m apart).

The geometry (m): 150 m straight on the motorway lane, a 80 m clothoid from curvature 0 to
-1/250 (a right-hand exit), 60 m of arc at R = 250 m, a 80 m clothoid back to 0, and 100 m of
straight exit road (heading -32 deg).  Clothoids are the road designer's transition curve
(curvature linear in arc length); the points come from integrating heading over arc length
with 1 mm steps.  Run: python scripts/gen_motorway_exit.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

OUT = Path(__file__).resolve().parents[1] / "scenarios" / "paths" / "motorway-exit.csv"
R, L_CLOTHOID, L_ARC, L_IN, L_OUT = 250.0, 80.0, 60.0, 150.0, 100.0
STEP, SPACING = 0.001, 2.0


def curvature(s: np.ndarray) -> np.ndarray:
    k = -1.0 / R
    s1, s2, s3 = L_IN, L_IN + L_CLOTHOID, L_IN + L_CLOTHOID + L_ARC
    s4 = s3 + L_CLOTHOID
    out = np.zeros_like(s)
    out = np.where((s >= s1) & (s < s2), k * (s - s1) / L_CLOTHOID, out)
    out = np.where((s >= s2) & (s < s3), k, out)
    out = np.where((s >= s3) & (s < s4), k * (1 - (s - s3) / L_CLOTHOID), out)
    return out


def main() -> None:
    total = L_IN + 2 * L_CLOTHOID + L_ARC + L_OUT
    s = np.arange(0.0, total + STEP / 2, STEP)
    heading = np.concatenate(
        [[0.0], np.cumsum(0.5 * (curvature(s[1:]) + curvature(s[:-1])) * STEP)]
    )
    x = np.concatenate([[0.0], np.cumsum(np.cos(0.5 * (heading[1:] + heading[:-1])) * STEP)])
    y = np.concatenate([[0.0], np.cumsum(np.sin(0.5 * (heading[1:] + heading[:-1])) * STEP)])
    x -= L_IN  # the exit's clothoid starts at x = 0
    keep = np.arange(0, s.size, round(SPACING / STEP))
    lines = [
        "# Motorway exit (scripts/gen_motorway_exit.py): 150 m straight, clothoid 80 m to",
        "# R 250 m (right), arc 60 m, clothoid 80 m, 100 m exit road. x, y in m.",
        "x,y",
    ]
    lines += [f"{x[i]:.4f},{y[i]:.4f}" for i in keep]
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"wrote {OUT} ({keep.size} points)")


if __name__ == "__main__":
    main()
