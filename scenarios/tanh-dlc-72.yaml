# The tanh double-lane-change path of Gong et al., "Model Predictive Control for Self-Driving
# Vehicles" (Chapter 5 code; docs/track-and-delay.md 1.4) at that code's 72 km/h (20 m/s), with the
# fixed MPC and G's weights over an ideal network: a cross-check against the textbook example.
name: tanh-dlc-72
description: "Gong et al. tanh double lane change, 72 km/h, MPC, no delay"
seed: 0
speed_kmh: 72.0
ts_s: 0.02
duration_s: null
track:
  kind: tanh
  lead_in_m: 100.0
  run_out_m: 60.0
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
