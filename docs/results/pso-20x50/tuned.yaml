# hilbench tune: Eq. 8 coefficients found by PSO (Eq. 9 fitness).
# scenario: scenarios/paper-dlc-120.yaml
# controller um-ampc, f_time 'np', weights 0.5/0.5, 20 particles x 50 iterations, 2 seeds
# best fitness: 0.692747 (1.0 = the scenario's own coefficients)
# Copy the block into a scenario, or pass each value as an override.
controller:
  horizon:
    k1: 0.0
    b1: -3.4060488010704084
    k2: 97.99731163637469
    b2: 9.893795143019716
    k3: 0.029945883741567054
    b3: -2.8879647425738972
