# The torque-limited scenario with ipopt_nmpc on the optimal-control layer
# (OcpIpoptNmpc: multiple shooting, the exact Hessian of the Lagrangian).
name: torque_limited_ms
torque_limit: [25, 7]
controllers:
  ipopt_nmpc: {transcription: multiple_shooting, hessian: exact}
