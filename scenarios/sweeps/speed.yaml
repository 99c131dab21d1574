# Speed study: MPC, AMPC and UM-AMPC on the paper's run (ISO 3888-2 centreline, Gaussian
# delay peak 3 Ts) from 60 to 120 km/h, two seeds per point. Eq. 8's speed term k1 Vx' makes
# the adaptive horizon grow with speed; the fixed MPC keeps Np 20.
#   hilbench sweep scenarios/sweeps/speed.yaml
name: speed
scenario: ../paper-dlc-120.yaml
grid:
  speed_kmh: [60.0, 80.0, 100.0, 120.0]
  controller.kind: [mpc, ampc, um-ampc]
replicates: 2
