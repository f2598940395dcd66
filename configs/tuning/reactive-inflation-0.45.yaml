# Tuning run of the reactive baseline (tools/tune-baselines): people inflation.
baselines:
  sampling:
    inflation_m: 0.45
