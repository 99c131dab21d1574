# The paper's scenario (paper-dlc-120.yaml: MPC, ISO 3888-2 centreline, 120 km/h, Gaussian
# delay peak 3 Ts) on the CommonRoad multi-body plant instead of hilbench's single-track
# model: a plant the controller's linear single-track model does not match (docs/plant.md).
# The plant step is 2 ms: RK4 at 2 ms stays within 3e-4 m of RK4 at 0.25 ms over a 3 s
# steering sine at half the cost of 1 ms (docs/benchmarks.md, scripts/bench_plants.py).
name: paper-dlc-120-commonroad-mb
description: "Section III on the CommonRoad multi-body plant: MPC, ISO 3888-2 centreline, 120 km/h, Gaussian delay peak 3 Ts"
seed: 1
speed_kmh: 120.0
ts_s: 0.02
duration_s: null
track:
  kind: iso3888-centreline
  lead_in_m: 100.0
  run_out_m: 60.0
  vehicle_width_m: 1.8
plant:
  kind: commonroad-mb
  dt_s: 0.002
controller:
  kind: mpc
  np: 20
  nc: 5
delay:
  kind: gaussian
  peak_ts: 3
  clip: truncate
sbw:
  cycle_s: null
  phase_s: 0.0
  policy: newest-arrival
clock:
  mode: lockstep
