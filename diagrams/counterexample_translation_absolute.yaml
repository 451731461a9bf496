# The counterexample of the paper's Section "Translations": the absolute translation law (13),
# v_i = sum_j a_ij (T_j - T_i) in the body frame, does not guarantee consensus. All rotations are
# R_i = diag(-1, -1, 1) and stay constant (rotation law "none"), and the translations lie in the
# xy-plane, so dT_i/dt = R_i v_i = sum_j a_ij (T_i - T_j): dT/dt = +(L kron I) T, unstable.
# The translations diverge exponentially (rate up to max Re(eig L) = 2 for this directed cycle).
# counterexample_translation_relative.yaml uses the relative law (14) on the same data: it
# converges, since dT/dt = -(L kron I) T for any rotations.
name: counterexample_translation_absolute
description: "Section 6.2 counterexample: law (13) with R_i = diag(-1,-1,1) and planar translations diverges"
num_agents: 5
seed: 0
level: kinematic
form: per_agent
horizon: 4.0
log_period: 0.05
initial:
  rotations: explicit
  translations: explicit
  poses:
  - [[-1, 0, 0, 1.0], [0, -1, 0, 0.0], [0, 0, 1, 0], [0, 0, 0, 1]]
  - [[-1, 0, 0, 0.3], [0, -1, 0, 0.9], [0, 0, 1, 0], [0, 0, 0, 1]]
  - [[-1, 0, 0, -0.8], [0, -1, 0, 0.6], [0, 0, 1, 0], [0, 0, 0, 1]]
  - [[-1, 0, 0, -0.7], [0, -1, 0, -0.5], [0, 0, 1, 0], [0, 0, 0, 1]]
  - [[-1, 0, 0, 0.2], [0, -1, 0, -1.1], [0, 0, 1, 0], [0, 0, 0, 1]]
formation:
  kind: none
law:
  kind: second
  rotation: none
  translation: absolute
graph:
  kind: cycle
  weight: 1.0
measurement:
  sampling_period: 0.0
integrator:
  scheme: runge_kutta3
  accuracy: 1.0e-06
  max_step: 0.1
