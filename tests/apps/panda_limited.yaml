# The Panda with torque limits that bind (the shipped scenario's, 87 and
# 12 N m, do not), a 20 % mismatch and a small GP, for app.compare.panda_limited.
name: panda_limited
robot:
  urdf: ../../urdf/panda.urdf
  base: panda_link0
  tip: panda_link8
  joints: 7
  armature: [0.6057, 0.6057, 0.4625, 0.4625, 0.2055, 0.2055, 0.2055]
mismatch: [0.2]
reference:
  offset: [0, -pi/4, 0, -3*pi/4, 0, pi/2, pi/4]
  sines:
    - amplitude: [0.4, 0.3, 0.4, 0.4, 0.5, 0.4, 0.5]
      frequency: [2, 2, 2, 2, 2, 2, 2]
      phase: [0, 0, 0, 0, 0, 0, 0]
torque_limit: [20, 30, 20, 25, 5, 5, 5]
gp:
  excitation: {points: 200}
  hyperparameter_points: 100
  max_iterations: 30
  sparse_points: 50
