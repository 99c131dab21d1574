# Luan et al. 2020, Section III baseline: the same fixed-horizon MPC run as paper-dlc-120.yaml
# (ISO 3888-2 centreline, 120 km/h, Ts 20 ms) with an ideal network: the gateway forwards
# every frame at once, so the SBW applies each command at its next cycle start.
name: paper-dlc-120-nodelay
description: "Section III baseline: MPC, ISO 3888-2 centreline, 120 km/h, no delay"
seed: 1
speed_kmh: 120.0
ts_s: 0.02
duration_s: null
track:
  kind: iso3888-centreline
  lead_in_m: 100.0
  run_out_m: 60.0
  vehicle_width_m: 1.8
controller:
  kind: mpc
  np: 20
  nc: 5
  horizon:
    scaling: paper    # Eq. 8 in periods of this Ts, as printed (AMPC / UM-AMPC)
delay:
  kind: none
clock:
  mode: lockstep
