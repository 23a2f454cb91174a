# A scenario with an out-of-range value on line 6 (app.compare.bad_scenario_file).
name: bad
controllers:
  mpc: {horizon: 5}
  nmpc:
    horizon:     0
