# The followable ISO 3888-2 path generated for the run's speed and friction, driven with the
# controller's DEFAULT horizons (seconds: Np 0.8 s, Nc 0.2 s; Eq. 8 time-scaled), no delay.
# The base of the robustness study (scenarios/sweeps/robustness.yaml).
name: followable-defaults
description: "Followable ISO 3888-2 path, default horizons, no delay"
seed: 0
speed_kmh: 120.0
ts_s: 0.02
track:
  kind: iso3888-followable
controller:
  kind: mpc
delay:
  kind: none
