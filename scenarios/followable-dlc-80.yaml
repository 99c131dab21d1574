# A double lane change a car can actually follow: the ISO 3888-2 gates with a path whose
# lateral acceleration stays within a margin of mu g, driven at 80 km/h by the fixed MPC over
# an ideal network. A sanity run: tracking errors here should be centimetres, not metres.
name: followable-dlc-80
description: "Followable ISO 3888-2 path, 80 km/h, MPC, no delay"
seed: 0
speed_kmh: 80.0
ts_s: 0.02
duration_s: null
track:
  kind: iso3888-followable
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
