# The Franka Panda (urdf/panda.urdf, written from ../shared/robots/
# panda_parameters.md): the paper's controllers on a 7-joint arm. The arm
# tracks a joint-space sinusoid about the classic configuration
# q = (0, -pi/4, 0, -3pi/4, 0, pi/2, pi/4) for 10 s with a 10 % model
# mismatch (every mass, centre-of-mass offset, inertia, damping and armature
# of the controllers' model times 1.1), under the URDF's torque limits
# (87 N m on joints 1-4, 12 N m on 5-7), applied by the plant and known to
# the controllers. nmpc_compare reads this file for --scenario panda;
# docs/scenario_files.md documents every key.
name: panda

# A URDF robot's scenario: the chain from base to tip of the file (relative
# to this file's folder), its moving joints, gravity in the base frame, and
# the rotor inertia (armature, kg m^2) of each joint, which URDF cannot say:
# the published reflected rotor inertias.
robot:
  urdf: ../urdf/panda.urdf
  base: panda_link0
  tip: panda_link8
  joints: 7
  gravity: [0, 0, -9.81]
  armature: [0.6057, 0.6057, 0.4625, 0.4625, 0.2055, 0.2055, 0.2055]

mismatch:
  - delta: 0.1

# q_ref(t) = offset + amplitude sin(frequency t + phase), per joint.
reference:
  offset: [0, -pi/4, 0, -3*pi/4, 0, pi/2, pi/4]
  sines:
    - amplitude: [0.4, 0.3, 0.4, 0.4, 0.5, 0.4, 0.5]
      frequency: [1, 1, 1, 1, 1, 1, 1]
      phase: [0, 0, 0, 0, 0, 0, 0]

start: {q: [0, -pi/4, 0, -3*pi/4, 0, pi/2, pi/4], dq: [0, 0, 0, 0, 0, 0, 0]}
dt: 0.01                  # s
duration: 10              # s
plant_substeps: 10        # RK4 steps of the true plant per period
torque_limit: urdf        # the <limit effort> of each joint

# The paper's tuning per joint (a weight left out is the paper's value for
# every joint: nmpc Q = 5000 on e, 20 on de, 0.5 on zeta, R = 0.1).
controllers:
  pd_id: {natural_frequency: 3, damping_ratio: 1}
  mpc: {horizon: 10, substeps: 1}
  nmpc: {horizon: 10, substeps: 1, max_iterations: 50}
  ipopt_nmpc: {horizon: 10, substeps: 1, max_cpu_time: 1.0}

# The 14 GPs (one forward and one inverse per joint, 21 inputs each): data
# from one excitation run on the true plant about the reference's centre.
gp:
  excitation: {seed: 1, points: 1000, torque_noise_std: 1.0,
               scale: [0.5, 0.4, 0.5, 0.5, 0.6, 0.5, 0.6]}
  ard: true
  hyperparameter_points: 400
  max_iterations: 100
  sparse_points: 150
