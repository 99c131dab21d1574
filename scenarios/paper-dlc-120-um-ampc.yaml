# Luan et al. 2020, Section V: UM-AMPC (delay upper bound from the SBW status timestamps,
# adaptive horizon of Eq. 8, uncertain model, state constraints of Eq. 18) on the same run as
# paper-dlc-120.yaml: ISO 3888-2 centreline, 120 km/h, Gaussian delay with peak 3 Ts, seed 1.
# The paper reports, against MPC: mean tracking error -54.57 %, peak -20.8 %, mean yaw-rate
# error -69.68 %, mean sideslip error -79.50 %.
name: paper-dlc-120-um-ampc
description: "Section V: UM-AMPC, ISO 3888-2 centreline, 120 km/h, Gaussian delay peak 3 Ts"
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
  kind: um-ampc
  np: 20              # starting horizon; Eq. 8 adapts it within [np_min, np_max]
  nc: 5
  horizon:
    scaling: paper    # Eq. 8 in periods of this Ts, as printed
    np_min: 5
    np_max: 80
    n: 4              # Nc = round(Np / n)
  constraints:
    enabled: true     # Eq. 18: sideslip, tyre slip (hard), lateral acceleration (soft)
    sideslip_max_deg: 12.0
    tyre_slip_max_deg: 2.5
    lateral_accel_soft_g: 0.9
delay:
  kind: gaussian
  peak_ts: 3
  clip: truncate
clock:
  mode: lockstep
