# The paper scenario with ipopt_nmpc as the paper-specific IpoptNmpc (single
# shooting on the tracking residual, dense); app.compare.ipopt_transcriptions
# compares it with the default (auto: OcpIpoptNmpc, OcpIpopt's condensed
# transcription).
name: paper_condensed
controllers:
  ipopt_nmpc: {transcription: condensed}
