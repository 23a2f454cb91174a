# A valid scenario of 10 steps of 1 ns: with --duration 3600 it would need
# 3.6e12 steps, which nmpc_compare must refuse (app.compare.duration_overflow).
name: tiny_dt
dt: 1e-9
duration: 1e-8
