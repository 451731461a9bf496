# The relative translation law (14), v_i = sum_j a_ij T_ij = sum_j a_ij R_i^T (T_j - T_i), on the
# data of the counterexample of Section "Translations" (counterexample_translation_absolute.yaml):
# R_i = diag(-1, -1, 1) constant (rotation law "none"), planar translations, a directed cycle.
# Here dT/dt = -(L kron I) T for any rotations, so the translations reach consensus, while the
# absolute law (13) diverges from the same data.
name: counterexample_translation_relative
description: "Section 6.2: the relative law (14) converges from the counterexample data of law (13)"
num_agents: 5
seed: 0
level: kinematic
form: per_agent
horizon: 20.0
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
  translation: relative
graph:
  kind: cycle
  weight: 1.0
measurement:
  sampling_period: 0.0
integrator:
  scheme: runge_kutta3
  accuracy: 1.0e-06
  max_step: 0.1
