# Fig. 1 (lower plots) of Thunberg, Goncalves & Hu: formation vs consensus under the first law (10).
# 5 agents, a random quasi-strongly connected graph with weights 0/1/2 (tree + uniform {0,1}
# matrix), initial rotations uniform on B_{pi/2}(I), translations uniform on the unit cube, and a
# desired formation G_i* drawn the same way. fig1_first_absolute.yaml uses the same seed, hence
# the same graph, initial conditions and formation (independent random streams).
name: fig1_first_relative
description: "Fig. 1, law (10): consensus of G~_i = G_i G_i*^-1 is the formation G_i^-1 G_j -> G_i*^-1 G_j*"
num_agents: 5
seed: 1
level: kinematic
form: per_agent
horizon: 10.0
log_period: 0.05
initial:
  rotations: ball
  max_angle: 1.5707963267948966
  translations: unit_cube
  frame: poses
formation:
  kind: random
  max_angle: 1.5707963267948966
law:
  kind: first_relative
graph:
  kind: random
  density: 0.5
measurement:
  sampling_period: 0.0
integrator:
  scheme: runge_kutta3
  accuracy: 1.0e-06
  max_step: 0.1
