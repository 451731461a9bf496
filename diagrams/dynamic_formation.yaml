# Formation control on the dynamic level (the paper's Sections "Formation" and 7): five rigid
# bodies in space (16) under the formation versions of the torque law (19) (y_ij from
# (R - R^T)^vee, name "sin") and the force law (20), k_i = 3: every variable is replaced by its
# formation coordinate G~_i = G_i G_i*^-1, omega~_i = R_i* omega_i, v~_i = R_i* v_i - omega~_i^ T_i*,
# "J_i(" becomes "J_i R_i*^T(" and "m_i(" becomes "m_i R_i*^T(" (dynamic_laws.py). Consensus of
# the G~_i is the formation G_i^-1 G_j -> G_i*^-1 G_j*.
#
# Same seed (graph, agents) as dynamic_torque_relative_force.yaml: the QSC, not strongly
# connected graph A = [[1,1,0,0,1], [0,1,0,0,1], [1,2,1,0,0], [0,1,1,1,0], [2,1,0,0,1]], the 12 kg
# 6U-CubeSat-like asymmetric inertia. Desired poses G_i*: rotations uniform on B_{pi/2}(I),
# translations uniform on the unit cube. Initial conditions are drawn in formation coordinates
# (frame: formation_coordinates): R~_i(0) uniform on B_{0.2}(I) -- the same draws as the
# consensus file, so Proposition 26 applies to the tilde variables with k_i = 3 exactly as
# there -- T~_i(0) on the unit cube, and G_i(0) = G~_i(0) G_i*; zero initial velocities
# (so omega~_i(0) = 0, v~_i(0) = 0). The tilde closed loop is the consensus closed loop: measured
# formation error max_{i,j} ||G_i^-1 G_j - G_i*^-1 G_j*||_F = 2.8e-4 at t = 5 s, 2.2e-8 at 10 s.
name: dynamic_formation
description: "Formation on the dynamic level: torque law (19) with (R - R^T)^vee and force law (20) in formation coordinates, k_i = 3"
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
  frame: formation_coordinates
  angular_velocities: zero
  linear_velocities: zero
formation:
  kind: random
  max_angle: 1.5707963267948966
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
