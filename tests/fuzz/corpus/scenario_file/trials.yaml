name: custom-1
plant: {m2: 3.0}
mismatch:
  - 0.25
  - {label: heavy_tip, factors: {m2: 1.5, b1: 0.5}}
  - {random: {seed: 7, low: -0.2, high: 0.2}}
reference:
  offset: [0.1, -0.2]
  sines:
    - {amplitude: [2*pi/3, -pi], frequency: [1, 2], phase: [pi, 0]}
torque_limit: [25, .inf]
dt: 0.02
controllers:
  ipopt_nmpc: {options: {acceptable_iter: 2, acceptable_tol: 1e-5, mu_strategy: adaptive}}
