# The paper scenario with ipopt_nmpc on the optimal-control layer by
# OcpIpopt's condensed transcription (OcpIpoptNmpc: the torques the only
# variables, the Gauss-Newton Hessian), named; app.compare.ipopt_transcriptions
# checks that it is what the default (auto) runs.
name: paper_ocp_condensed
controllers:
  ipopt_nmpc: {transcription: ocp_condensed}
