# ISO 3888-1 double lane change (part 1, the "severe lane change": lanes of 15 / 25 / 15 m,
# transitions of 30 / 25 m, lane 3 offset 3.5 m; docs/track-and-delay.md) on its lane centre
# line at 60 km/h, MPC with the default horizons, no delay.  The centre line asks for up to
# 0.0405 1/m (11.3 m/s^2 at 60 km/h, above mu g): the controller cuts it, as on ISO 3888-2.
name: iso3888-1-60
description: "ISO 3888-1 centre line, 60 km/h, MPC, no delay"
seed: 0
speed_kmh: 60.0
ts_s: 0.02
track:
  kind: iso3888-1-centreline
  lead_in_m: 100.0
  run_out_m: 60.0
  vehicle_width_m: 1.8
controller:
  kind: mpc
delay:
  kind: none
