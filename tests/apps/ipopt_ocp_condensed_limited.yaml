# The torque-limited scenario with ipopt_nmpc on the optimal-control layer
# by OcpIpopt's condensed transcription (OcpIpoptNmpc, Gauss-Newton).
name: torque_limited_ocp_condensed
torque_limit: [25, 7]
controllers:
  ipopt_nmpc: {transcription: ocp_condensed}
