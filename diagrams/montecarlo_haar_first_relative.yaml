# Monte Carlo campaign of Thunberg, Goncalves & Hu, Section 5.1: law (10), 5 agents, a random
# quasi-strongly connected graph per run (tree + uniform {0,1} matrix, weights 0/1/2), initial
# rotations uniform (Haar) on SO(3) and translations uniform on the unit cube. Paper: 910 of 1000
# runs reached consensus. The campaign (drake_consensus.experiments / drake-consensus montecarlo)
# replaces the seed of run k by montecarlo.derive_seed(seed, k). No formation: the G~_i of the
# paper obey the consensus law exactly, so drawing them directly (G* = I) gives the same counts.
# Horizon: experiments.MONTE_CARLO_HORIZON (100 s; the count is also read at 50 s to show its
# sensitivity; by then it changes by < 0.5 % per doubling); form swarm (vectorized, same numbers
# as per_agent).
name: montecarlo_haar_first_relative
description: "Sec. 5.1 Monte Carlo, law (10), initial rotations uniform (Haar) on SO(3) (paper: 910/1000)"
num_agents: 5
seed: 0
level: kinematic
form: swarm
horizon: 100.0
log_period: 0.5
initial:
  rotations: haar
  translations: unit_cube
  frame: poses
formation:
  kind: none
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
  max_step: 0.5
