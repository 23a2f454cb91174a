# The paper scenario with ipopt_nmpc on the optimal-control layer by
# OcpIpopt's condensed transcription (OcpIpoptNmpc: the torques the only
# variables, the Gauss-Newton Hessian); app.compare.ipopt_transcriptions
# compares it with IpoptNmpc's.
name: paper_ocp_condensed
controllers:
  ipopt_nmpc: {transcription: ocp_condensed}
