# dynamic_torque_relative_force.yaml (Section 7, torque law (19) with (R - R^T)^vee and force
# law (20), k_i = 3, same seed 2: same graph and initial conditions) with Drake's MultibodyPlant
# as the plant: five free bodies (quaternion floating joints, zero gravity) with the same spatial
# inertia (12 kg, the asymmetric 6U-CubeSat-like J about the centre of mass), driven by
# externally applied body wrenches. The adapters convert MultibodyPlant's world-frame velocities
# [w_W; v_W] to the body twists [omega; v] of (16) (systems/multibody_agents.py). The closed loop
# is the same as with plant: rigid_body; tests/test_dynamic_scenarios.py checks that both give
# the same trajectory (to 1e-6 or better with tight integration).
name: dynamic_multibody_plant
description: "MultibodyPlant plant; Section 7, torque law (19) with (R - R^T)^vee and force law (20), k_i = 3: convergence to consensus"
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
  plant: multibody
integrator:
  scheme: runge_kutta3
  accuracy: 1.0e-06
  max_step: 0.1
