# The paper scenario with ipopt_nmpc on the optimal-control layer
# (OcpIpoptNmpc: multiple shooting, the exact Hessian of the Lagrangian);
# app.compare.ipopt_transcriptions compares it with the default (OcpIpopt's
# condensed transcription).
name: paper_ms
controllers:
  ipopt_nmpc: {transcription: multiple_shooting, hessian: exact}
