# Fig. 3 of Thunberg, Goncalves & Hu: law (10) under discrete sampling, additive absolute noise and
# switching between random quasi-strongly connected graphs. The graph switches at 10 Hz, the same
# as the sampling frequency; the measured rotations are R_i + hat(eta_i) with |eta_i| = 0.1 (a
# random skew-symmetric matrix, not a rotation). The initial rotations of the formation
# coordinates G~_i(0) = G_i(0) G_i*^-1 are uniform on B_{pi/2}(I), the translations uniform on
# the unit cube. The agents are propagated exactly between samples (G <- G exp(xi h)), as in the
# paper. With noise the disagreement settles at a noise floor instead of vanishing.
name: sampled_noisy_switching_first_relative
description: "Fig. 3, law (10): sampled at 10 Hz, additive noise 0.1, switching QSC graphs at 10 Hz"
num_agents: 5
seed: 3
level: kinematic
form: per_agent
horizon: 10.0
log_period: 0.05
initial:
  rotations: ball
  max_angle: 1.5707963267948966
  translations: unit_cube
  frame: formation_coordinates
formation:
  kind: random
  max_angle: 1.5707963267948966
law:
  kind: first_relative
graph:
  kind: switching_random
  density: 0.5
  switching_period: 0.1
measurement:
  sampling_period: 0.1
  noise: additive
  magnitude: 0.1
  exact_sampled_agents: true
integrator:
  scheme: runge_kutta3
  accuracy: 1.0e-06
  max_step: 0.1
