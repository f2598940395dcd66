format: ahead-run
agent: ahead
seed: 1
episode: builtin:empty_corridor
real_time: false
perception: false
llm: true
mission:
  instruction: Go through the corridor ahead into the far room and stop in its middle.
  route_hint: true
  route: [[4, 0], [6, 0], [8, 0], [10, 0], [11.25, 0], [12.5, 0]]
faults: []
config_digest: 9006f5df3add8d4f
parameters: |
  loop:
    period_s: 0.05
    budget_ms:
      sense: 0.5
      scan: 2.5
      waypoints: 1
      tracking: 1
      forecast: 1.5
      mapping: 0.3
      pra: 1
      agent: 2
    tick_deadline_ms: 40
  robot:
    radius_m: 0.1
    max_speed_mps: 0.5
    max_reverse_mps: 0.1
    max_angular_radps: 1.2
    max_linear_accel_mps2: 1
    max_angular_accel_radps2: 4
    command_timeout_ms: 500
    wheel_track_m: 0.18
  people:
    radius_m: 0.25
  can:
    status_timeout_ms: 300
    mode_retry_ms: 100
    connect_timeout_s: 1
  emulator:
    loop_period_us: 10000
    battery_dv: 252
  record:
    view0_every_frames: 1
    views_every_frames: 10
    sogm_every_forecasts: 5
    map_period_s: 1
    chunk_close_s: 1
    chunk_kib: 1024
  safety:
    max_odometry_age_ms: 100
    max_scan_age_ms: 150
    overruns_to_degraded: 3
    degraded_timeout_s: 2
    recover_after_s: 1
  camera:
    views: 12
    width_px: 64
    height_px: 64
    hfov_rad: 1.5707963267948966
    view_spacing_rad: 0.5235987755982988
    height_m: 1.5
    min_depth_m: 0.1
    max_depth_m: 10
  sim:
    camera_period_s: 0.1
    episode_limit_s: 125
    route_hint: true
    trail_sample_s: 0.5
    depth_noise:
      stddev_per_m: 0
      dropout_prob: 0
    odometry_drift:
      yaw_bias_radps: 0
      scale_error: 0
    crowd:
      height_m: 1.7
      speed_mean_mps: 1.2
      speed_std_mps: 0.2
      speed_min_mps: 0.5
      speed_max_mps: 1.8
      see_robot: false
      relaxation_s: 0.5
      person_strength_mps2: 2.1
      person_range_m: 0.3
      anisotropy: 0.35
      wall_strength_mps2: 6
      wall_range_m: 0.1
      idle_sway_m: 0.08
      waypoint_reached_m: 0.3
      stuck_timeout_s: 6
      background_density_ppm2: 0.02
    mp3d:
      resolution_m: 0.05
      disc_radius_m: 1
      corridor_width_m: 1
      layer_gap_m: 0.5
      ceiling_height_m: 2.5
    metrics:
      success_distance_m: 3
      collision_window_s: 0.25
      step_equivalent_s: 0.25
      intimate_zone_m: 0.45
      personal_zone_m: 1.2
      wait_speed_mps: 0.05
      wait_yaw_rate_radps: 0.1
  perception:
    stale_after_s: 0.1
    scan:
      obstacle_min_height_m: 0.1
      obstacle_max_height_m: 1.8
      structure_height_m: 1.9
      run_tolerance_m: 0.05
      run_tolerance_per_m: 0.03
      max_range_m: 8
      blind_floor_range_m: 3
      blind_fraction: 0.25
      min_points_per_cell: 2
      max_map_points: 2048
    waypoints:
      clearance_m: 0.16
      open_clearance_m: 0.6
      openness_range_m: 6
      detour_factor: 1.6
      detour_slack_m: 0.6
      snap_radius_m: 0.25
      preferred_distance_m: 2.5
      min_distance_m: 1
      distance_sigma_m: 0.6
      nms_angle_deg: 21
      nms_distance_m: 1.25
      min_heat: 0.15
      forward_bias: 0.15
    detector:
      surface_bias_m: 0.196
      max_extent_m: 2.5
      min_returns: 4
      static_occupied: 0.5
    tracker:
      gate_m: 1
      measurement_sigma_m: 0.08
      acceleration_sigma_mps2: 1
      initial_velocity_sigma_mps: 1
      confirm_hits: 2
      coast_timeout_s: 1
      moving_on_mps: 0.3
      moving_off_mps: 0.2
    sogm:
      manoeuvre_sigma_mps: 0.25
      standing_drift_mps: 0.05
      cutoff_sigmas: 2.5
      max_window_m: 2
      structure_occupancy: 1
    mapping:
      resolution_m: 0.1
      band_min_m: 0.1
      band_max_m: 1.8
      carve_every: 16
      max_range_m: 6
      period_s: 0.5
      modelled_latency_s: 0.3
  planning:
    pra:
      margin_m: 0.15
      static_radius_m: 0.06
      arrival_sigma_s: 0.4
      arrival_sigma_per_s: 0.15
      low_at: 0.15
      medium_at: 0.35
      high_at: 0.6
      source_at: 0.3
    risk_compiler:
      seed_at: 0.5
      grow_at: 0.25
      relevant_at: 0.3
    controller:
      max_decision_age_s: 3
      max_answer_age_s: 5
      min_decision_interval_s: 0.5
      subgoal_trigger_m: 1
      max_plan_age_s: 12
      fallback_stop_after_s: 10
      hold_patience_s: 4
      invalidate_radius_m: 0.6
      invalidate_margin_s: 0.5
      switch_angle_rad: 0.7853981633974483
    executor:
      cruise_mps: 0.5
      turn_radps: 1
      heading_gain: 2
      turn_tolerance_rad: 0.035
      timeout_factor: 3
      min_timeout_s: 2
    reflex:
      horizon_s: 0.5
      samples: 4
      people_threshold: 0.5
      track_margin_m: 0.15
      track_lag_s: 0.15
      min_speed_mps: 0.005
      near_margin_m: 0.02
      near_horizon_s: 0.15
    follower:
      cruise_mps: 0.5
      lookahead_m: 0.6
      heading_gain: 2
      turn_in_place_rad: 0.8
      reached_m: 0.25
      timeout_s: 12
    brain:
      risk_penalty_m:
        none: 0
        low: 0.4
        medium: 1.5
        high: 4
      hysteresis_bonus_m: 0.4
      hysteresis_angle_rad: 0.6
      stop_distance_m: 1
      progress_step_m: 0.3
      stall_grace_s: 6
      stall_cost_mps: 0.25
      stall_cost_max_m: 6
      blocked_stop_distance_m: 2
      blocked_stop_after_s: 6
      subgoal_reached_m: 1
    cerebellum:
      event_margin_s: 0.5
      zone_padding_m: 0.5
      min_turn_deg: 7.5
      leg_tolerance_m: 0.07
      detour_patience_s: 6
      detour_clearance_m: 0.8
      detour_reach_m: 1
    backend: "offline"
    latency:
      brain_s: 1.5
      cerebellum_s: 0.8
    llm:
      brain_history_tokens: 300
      brain_images: true
      brain_image_px: 224
      base_url: "https://api.openai.com/v1"
      brain_model: "gpt-4o-2024-05-13"
      cerebellum_model: "gpt-3.5-turbo"
      api_key_env: "OPENAI_API_KEY"
      schema_placement: response_format
      connect_timeout_ms: 3000
      total_timeout_ms: 20000
      request_deadline_ms: 5000
      max_retries: 3
      backoff_initial_ms: 500
      backoff_max_ms: 8000
  baselines:
    sampling:
      linear_samples: 7
      angular_samples: 15
      window_s: 0.5
      horizon_s: 2
      anticipatory_horizon_s: 3
      step_s: 0.1
      goal_weight: 1
      clearance_weight: 0.3
      speed_weight: 0.2
      people_weight: 6
      inflation_m: 0.45
      min_clearance_m: 0.12
      forecast_collision_share: 0.2
      forecast_collision_horizon_s: 1.5
    guidance:
      stop_distance_m: 1
      lookahead_m: 1
    route_follower:
      cruise_mps: 0.5
      heading_gain: 2
      turn_in_place_rad: 0.8
      waypoint_reached_m: 0.6
      stop_distance_m: 0.4
