# Tuning run of the anticipatory baseline (tools/tune-baselines): forecast-collision share.
baselines:
  sampling:
    forecast_collision_share: 0.2
