# The 9-cell check of the default horizons (docs/modelling.md, scaling: base).
# MPC, AMPC and UM-AMPC on the followable ISO 3888-2 path of each cell's speed, Gaussian delay
# peak 3 Ts, seed 1, at 40 / 80 / 120 km/h x Ts 0.01 / 0.02 / 0.05 s (27 runs, ~2 CPU min).
#   hilbench sweep scenarios/sweeps/adaptive-cells.yaml --out runs/adaptive-cells
#   python scripts/adaptive_cells.py runs/adaptive-cells
name: adaptive-cells
scenario: ../followable-defaults.yaml
overrides:
  delay.kind: gaussian
  delay.peak_ts: 3.0
  seed: 1
grid:
  speed_kmh: [40.0, 80.0, 120.0]
  ts_s: [0.01, 0.02, 0.05]
  controller.kind: [mpc, ampc, um-ampc]
