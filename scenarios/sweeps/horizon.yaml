# Luan et al. 2020, Section IV, Fig. 7: the fixed-horizon MPC under the Section III delay
# (Gaussian, peak 3 Ts) with the prediction horizon Np from 10 to 80 steps. Nc follows Np
# (Nc = round(Np / 4), the n = 4 of Eq. 7) through a link, so each point is one consistent
# (Np, Nc) pair. Np > 80 is the paper's real-time limit (> 50 ms per solve in MATLAB).
#   hilbench sweep scenarios/sweeps/horizon.yaml
name: horizon
scenario: ../paper-dlc-120.yaml
overrides:
  controller.kind: mpc
grid:
  controller.np: [10, 20, 30, 40, 50, 60, 70, 80]
link:
  controller.nc: {from: controller.np, scale: 0.25, round: true}
