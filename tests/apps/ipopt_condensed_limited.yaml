# The torque-limited scenario with ipopt_nmpc as the paper-specific
# IpoptNmpc (single shooting on the tracking residual, dense).
name: torque_limited_condensed
torque_limit: [25, 7]
controllers:
  ipopt_nmpc: {transcription: condensed}
