# Section 7 "Illustrative examples" of Thunberg, Goncalves & Hu (Figure "Convergence to consensus",
# upper row): five rigid bodies in space (16) under the torque law (18) (absolute rotations
# x_i = so3_log(R_i) and the neighbours' angular velocities) and the force law (20), k_i = 3.
# dynamic_torque_relative_force.yaml runs (19) + (20) from the same graph and initial conditions
# (same seed: independent random streams).
#
# Graph: a random quasi-strongly connected graph with entries 0, 1, 2 (spanning tree + uniform
# {0, 1} matrix, as in Section 5.1). Seed 2 draws one that is NOT strongly connected (centres:
# agents 1, 2 and 5; nobody but agent 4 listens to agent 3, nobody listens to agent 4):
#   A = [[1,1,0,0,1], [0,1,0,0,1], [1,2,1,0,0], [0,1,1,1,0], [2,1,0,0,1]]  (rows are receivers).
# Agents: a 6U-CubeSat-like body, 12 kg, 0.1 x 0.2 x 0.3 m, asymmetric inertia with small
# products of inertia (principal moments 0.0496, 0.1001, 0.1303 kg m^2). The laws cancel the
# gyroscopic term, so the closed loop does not depend on J or m.
# Initial conditions: rotations uniform on the ball B_{0.2}(I), translations uniform on the unit
# cube, zero initial velocities: max_i |(x_i(0), omega-bar_i(0))| = 0.834 (squared 0.70), inside
# the ball B-bar_{q,6}, q < pi, of Proposition 24 in either reading of the paper.
#
# Proposition 24 does NOT apply: it needs a strongly connected graph, and the paper's example
# (like this file) uses a quasi-strongly connected one. What happens: the ball is still invariant
# (the proof's V_i = |(x_i, omega-bar_i)|^2 / 2 is non-increasing for every graph), and the agents
# still converge to x = 0 (all R_i -> I, as in the remark after the proof): the only equilibrium
# is x = 0 since (L + D^-1) is invertible, and the linearization [[-L, I], [-I, -D]] is Hurwitz,
# slowest eigenvalue -0.49 for this graph (over 12,000 random non-strongly connected QSC graphs,
# n = 2..7, the largest real part was -0.21). Convergence is slower than with (19): measured
# (runge_kutta3, accuracy 1e-6) max_i |x_i - x_1| = 8.5e-3 at t = 2 s, 1.7e-4 at 10 s, 1.3e-6 at
# 20 s (rate e^{-0.49 t}); from B_{pi/2}(I) it converges as well. Translations: as for (19).
name: dynamic_torque_absolute_force
description: "Section 7, torque law (18) and force law (20), k_i = 3, quasi-strongly connected graph: convergence to consensus"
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
    rotation: absolute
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
