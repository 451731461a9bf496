# Fig. 2 (left) of Thunberg, Goncalves & Hu: attitude consensus under the second rotation law (11),
# omega_i = sum_j a_ij (y_j - y_i), with the representation y = (R - R^T)^vee (name "sin":
# 2 sin(theta) u, injectivity radius r = pi/2). 5 agents, a random quasi-strongly connected graph
# built as in Section 5.1, initial rotations uniform on B_{pi/2}(I). Translations are not
# controlled (translation: none): the figure shows the rotations only.
# fig2_second_relative_sin.yaml runs law (12) from the same initial rotations and graph (same seed).
name: fig2_second_absolute_sin
description: "Fig. 2 (left), law (11) with (R - R^T)^vee: Frobenius errors between the first and the other rotations"
num_agents: 5
seed: 2
level: kinematic
form: per_agent
horizon: 12.0
log_period: 0.05
initial:
  rotations: ball
  max_angle: 1.5707963267948966
  translations: unit_cube
formation:
  kind: none
law:
  kind: second
  rotation: absolute
  translation: none
  representation: sin
graph:
  kind: random
  density: 0.5
measurement:
  sampling_period: 0.0
integrator:
  scheme: runge_kutta3
  accuracy: 1.0e-06
  max_step: 0.1
