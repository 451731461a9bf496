# Law (10) read in the spatial frame (dG/dt = xi^ G, law10_spatial.py), the paper's Monte Carlo
# set-up of Section 5.1 with initial rotations uniform on B_{pi/2}(I), ROTATIONS ONLY: translations start at
# zero and stay there (the spatial reading's translations drift to ~1e6 m and make a 100 s run
# cost ~70 s, docs/paper_notes.md). Run from the repository root:
#   PYTHONPATH=docs/readings drake-consensus montecarlo docs/readings/law10_spatial_ball.yaml --runs 1000
name: law10_spatial_ball
description: "law (10) in the spatial frame, rotations only, initial rotations uniform on B_{pi/2}(I)"
num_agents: 5
seed: 0
level: kinematic
form: swarm
horizon: 100.0
log_period: 0.5
initial:
  rotations: ball
  max_angle: 1.5707963267948966
  translations: zero
  frame: poses
formation:
  kind: none
law:
  kind: custom
  function: "law10_spatial:law10_spatial"
graph:
  kind: random
  density: 0.5
measurement:
  sampling_period: 0.0
integrator:
  scheme: runge_kutta3
  accuracy: 1.0e-06
  max_step: 0.5
