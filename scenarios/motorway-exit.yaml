# A real-world-like path from waypoints: leaving a motorway at 80 km/h through a right-hand exit
# (clothoid 80 m to R 250 m, arc, clothoid back; scenarios/paths/motorway-exit.csv), UM-AMPC
# with its default horizons under Gaussian network delay peak 3 Ts.  Peak a_y of the path at
# 80 km/h: v^2 / R = 1.98 m/s^2.
name: motorway-exit
description: "Motorway exit from waypoints (clothoid), 80 km/h, UM-AMPC, Gaussian peak 3 Ts"
seed: 0
speed_kmh: 80.0
ts_s: 0.02
track:
  kind: waypoints
  waypoints_file: paths/motorway-exit.csv
controller:
  kind: um-ampc
delay:
  kind: gaussian
  peak_ts: 3.0
  clip: truncate
