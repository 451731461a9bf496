# Section 7 "Illustrative examples" of Thunberg, Goncalves & Hu (Figure "Convergence to consensus",
# lower row): five rigid bodies in space (16) under the torque law (19) (relative rotations
# y_ij = (R_ij - R_ij^T)^vee, name "sin", plus relative angular velocities and the own omega_i)
# and the force law (20), k_i = 3 in both. dynamic_torque_absolute_force.yaml runs (18) + (20) from
# the same graph and initial conditions (same seed: independent random streams).
#
# Graph: a random quasi-strongly connected graph with entries 0, 1, 2 (spanning tree + uniform
# {0, 1} matrix, as in Section 5.1). Seed 2 draws one that is NOT strongly connected (centres:
# agents 1, 2 and 5; nobody but agent 4 listens to agent 3, nobody listens to agent 4):
#   A = [[1,1,0,0,1], [0,1,0,0,1], [1,2,1,0,0], [0,1,1,1,0], [2,1,0,0,1]]  (rows are receivers).
# Agents: a 6U-CubeSat-like body, 12 kg, 0.1 x 0.2 x 0.3 m, asymmetric inertia with small
# products of inertia (principal moments 0.0496, 0.1001, 0.1303 kg m^2, triangle inequality holds).
# The laws cancel the gyroscopic term, so the closed loop does not depend on J or m (they set the
# torques and forces: at most 0.52 N m and 96 N here, at t = 0, at the paper's time scale of seconds).
# Initial conditions: rotations uniform on the ball B_{0.2}(I) (max |x_i(0)| = 0.195 rad),
# translations uniform on the unit cube, zero initial velocities.
#
# Proposition 26 (QSC graph, law (19)) applies: with r = pi/2 (injectivity radius of "sin"),
# r1 = max |x_i(0)| = 0.195 < r2 < r/2 = 0.785 and q = max |omega-bar'_i(0)| = 1.60, the paper's
# gain bound k >= q r2 / (r2 - r1) needs k >= 2.13 and the corrected bound of
# tests/test_dynamic_closed_loop.py, k >= q / (r2 - r1), needs k >= 2.71 (r2 -> r/2): k_i = 3 is
# enough for both. The force law (20) converges for any initial condition.
# Measured (runge_kutta3, accuracy 1e-6): max_i |x_i - x_1| = 3.9e-3 at t = 2 s, 5.6e-7 at 5 s,
# 1.7e-13 at 10 s (omega-bar' = omega-bar'(0) e^{-3t}); max_i |T_i - T_1| = 2.8e-4 at 5 s,
# 1.5e-12 at 15 s. The agents agree on a common rotation, not the identity (relative law).
name: dynamic_torque_relative_force
description: "Section 7, torque law (19) with (R - R^T)^vee and force law (20), k_i = 3: convergence to consensus"
num_agents: 5
seed: 2
level: dynamic
form: per_agent
horizon: 20.0
log_period: 0.05
initial:
  rotations: ball
  max_angle: 0.2
  translations: unit_cube
  frame: poses
  angular_velocities: zero
  linear_velocities: zero
formation:
  kind: none
graph:
  kind: random
  density: 0.5
measurement:
  sampling_period: 0.0
dynamic:
  law:
    rotation: relative
    translation: force
    representation: sin
    rotation_gain: 3.0
    translation_gain: 3.0
  inertia: [[0.130, -0.003, 0.002], [-0.003, 0.100, 0.004], [0.002, 0.004, 0.050]]
  mass: 12.0
  plant: rigid_body
integrator:
  scheme: runge_kutta3
  accuracy: 1.0e-06
  max_step: 0.1
