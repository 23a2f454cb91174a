# The torque-limited scenario (SCENARIO.md): the paper scenario with actuator
# limits |tau1| <= 25 N m and |tau2| <= 7 N m, applied by the plant and known
# to the controllers; otherwise as paper.yaml (the two-link arm of Table I
# tracking q_ref = (pi/3 sin t, pi/6 sin t) from q = (pi/4, 0) for 10 s, the
# paper's tuning, 10, 20 and 30 % model mismatch). nmpc_compare reads this file for
# --scenario torque_limited; docs/scenario_files.md documents every key; a key left out
# keeps the paper scenario's value.
name: torque_limited

# The true plant (Table I): masses kg, lengths m, inertias kg m^2 about each
# centre of mass, viscous friction N m s/rad, gravity m/s^2.
plant: {m1: 2.75, m2: 2.75, l1: 0.4, l2: 0.4, lc1: 0.2, lc2: 0.2,
        I1: 0.15, I2: 0.15, b1: 1.0, b2: 1.0, g: 9.81}

# The trials: the controllers' nominal model has each of the ten parameters
# (not g) times (1 + delta). Other kinds of trial:
#   - {label: heavy_tip, factors: {m2: 1.5, I2: 1.4}}         per parameter
#   - {label: draw7, random: {seed: 7, low: -0.2, high: 0.2}}  one random draw
mismatch:
  - delta: 0.1
  - delta: 0.2
  - delta: 0.3

# nmpc_compare --sweep N --seed S: draw d scales each parameter by its own
# 1 + u, u uniform in [low, high] (scenario_file.h).
sweep: {low: 0.0, high: 0.3}

# q_ref(t) = offset + sum of amplitude sin(frequency t + phase), per joint (rad, rad/s).
reference:
  offset: [0, 0]
  sines:
    - {amplitude: [pi/3, pi/6], frequency: [1, 1], phase: [0, 0]}

start: {q: [pi/4, 0], dq: [0, 0]}   # rad, rad/s
dt: 0.01                  # s, control period (torque held over it)
duration: 10              # s: 1000 control steps
plant_substeps: 10        # RK4 steps of the true plant per period
torque_limit: [25, 7]     # N m: plant saturation, known to the controllers

# Each family's options (the gp_* and *_rti variants share their parent's).
controllers:
  pd_id: {natural_frequency: 3, damping_ratio: 1}
  mpc:
    horizon: 10
    substeps: 1           # RK4 steps of the prediction per period
    Q: [1, 1, 4, 4, 3, 3] # on z = (e, de, zeta)
    R: [0.002, 0.002]     # on the commanded acceleration v
    inverse_in_prediction: true
    max_qp_iterations: 50
  nmpc:
    horizon: 10
    substeps: 1
    Q: [5000, 5000, 20, 20, 0.5, 0.5]
    R: [0.1, 0.1]         # on the torque
    max_iterations: 50
    step_tolerance: 1e-8
    max_line_search_steps: 10
    armijo: 1e-4
    cost_resolution: 1e-10
    transcription: auto   # multiple shooting from horizon 20 on (the _rti ones: 10), else condensed (docs/ocp.md)
  ipopt_nmpc:
    horizon: 10
    substeps: 1
    Q: [5000, 5000, 20, 20, 0.5, 0.5]
    R: [0.1, 0.1]
    tolerance: 1e-8
    max_iterations: 100
    max_cpu_time: 1.0     # s per solve
    print_level: 0
    linear_solver: mumps
    hessian: gauss-newton # or limited-memory; exact with multiple_shooting
    transcription: auto   # OcpIpoptNmpc condensed (ocp_condensed); condensed: IpoptNmpc; multiple_shooting (docs/ocp.md)
    warm_start: true
    cost_resolution: 1e-10  # stop after > 10 halvings if the change is below this x the cost (0: off)
    # options: {acceptable_iter: 3}   # any further Ipopt option by name

# The four GPs: data from one excitation run on the true plant (docs/gp.md).
gp:
  excitation: {seed: 1, points: 1000, torque_noise_std: 1.0}
  ard: true
  hyperparameter_points: 400
  max_iterations: 100
  sparse_points: 150
