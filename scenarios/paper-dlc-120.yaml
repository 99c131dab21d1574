# Luan et al. 2020, Section III: the fixed-horizon MPC tracking the ISO 3888-2 double-lane-change
# centreline at 120 km/h while the gateway delays every target-angle frame by a random,
# Gaussian-distributed time clipped to [0, 3 Ts] (the paper's worst case, "peak 3Ts").
# Compare with paper-dlc-120-nodelay.yaml (same run without delay); the paper's sweep is
# this file with delay.peak_ts overridden to 1, 2 and 3.
# Expect metres of tracking error: this centreline asks for far more than mu g at 120 km/h
# (docs/track-and-delay.md 1.2); the paper's results are relative.
name: paper-dlc-120
description: "Section III: MPC, ISO 3888-2 centreline, 120 km/h, Gaussian delay peak 3 Ts"
seed: 1
speed_kmh: 120.0
ts_s: 0.02            # assumed Ts (the paper only implies Ts < 50 ms; docs/modelling.md)
duration_s: null      # run until the vehicle passes the end of the track
track:
  kind: iso3888-centreline
  lead_in_m: 100.0    # straight lead-in before the first gate
  run_out_m: 60.0
  vehicle_width_m: 1.8
controller:
  kind: mpc           # fixed Np / Nc, G's weights (docs/modelling.md, Eq. 17-18)
  np: 20
  nc: 5
  horizon:
    scaling: paper    # Eq. 8 in periods of this Ts, as printed (AMPC / UM-AMPC)
delay:
  kind: gaussian      # mean peak/2, std peak/6 by default (DelayConfig)
  peak_ts: 3          # clip to [0, 3 Ts] = [0, 60 ms]
  clip: truncate
sbw:
  cycle_s: null       # SBW cycle = Ts; mailbox sampled only at cycle starts (Fig. 2)
  phase_s: 0.0
  policy: newest-arrival
clock:
  mode: lockstep      # deterministic virtual time: same seed, same log bytes
