# A short scenario for the sweep tests: the paper scenario for 0.5 s, the
# GPs on 200 excitation points.
name: short
duration: 0.5
sweep: {low: -0.2, high: 0.4}
gp:
  excitation: {points: 200}
  hyperparameter_points: 100
  sparse_points: 40
