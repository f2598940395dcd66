#include "sim_hal/sim_world.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace ahead::sim {

// count walkers like `person` (goals from region, or the graph when -1), each at a free
// point at least 2 m from the robot's start and clear of the people placed before.
void SimWorld::add_walkers(std::vector<PersonSpec>& specs, int count, int region, const PersonSpec& person,
                           rt::Rng& rng) const {
  const WorldMap& map = *episode_.map;
  const Point2 robot{episode_.start.x_m, episode_.start.y_m};
  const double radius_m = person.radius_m.value_or(config_.crowd.radius_m);
  const double clearance_needed = radius_m + 0.05;
  auto far_enough = [&](const Point2& p) {
    if (norm(p - robot) < 2.0 || map.clearance_m(p) < clearance_needed) return false;
    for (const PersonSpec& s : specs) {
      if (norm(s.start_m - p) < radius_m + s.radius_m.value_or(config_.crowd.radius_m) + 0.2) return false;
    }
    return true;
  };
  for (int i = 0; i < count; ++i) {
    PersonSpec spec = person;
    spec.behavior = PersonBehavior::kWalker;
    spec.region = region;
    bool placed = false;
    for (int attempt = 0; attempt < 200 && !placed; ++attempt) {
      Point2 p;
      if (region >= 0) {
        const Region& r = episode_.regions[static_cast<size_t>(region)];
        p = uniform_point(rng, r.min_m, r.max_m);
      } else if (episode_.graph && episode_.graph->size() > 0) {
        // Near a random viewpoint, so walkers start on the navigable graph.
        const Point2 node = episode_.graph->nodes[rng.below(episode_.graph->size())];
        p = node + uniform_point(rng, {-0.5, -0.5}, {0.5, 0.5});
      } else {
        const Point2 lo = map.origin_m();
        const Point2 size_cells{static_cast<double>(map.width_cells()), static_cast<double>(map.height_cells())};
        p = uniform_point(rng, lo, lo + size_cells * map.resolution_m());
      }
      if (far_enough(p)) {
        spec.start_m = p;
        spec.heading_rad = rng.uniform(-std::numbers::pi, std::numbers::pi);
        placed = true;
      }
    }
    if (placed) specs.push_back(spec);
  }
}

void SimWorld::add_background_crowd(std::vector<PersonSpec>& specs, rt::Rng& rng) const {
  for (const WalkerGroup& group : episode_.walker_groups)
    add_walkers(specs, group.count, group.region, group.person, rng);
  int count = episode_.crowd_count;
  if (count < 0) count = static_cast<int>(std::lround(episode_.crowd_density_per_m2 * episode_.map->free_area_m2()));
  PersonSpec walker;
  walker.label = "background walker";
  add_walkers(specs, count, episode_.crowd_region, walker, rng);
}

rt::Status SimWorld::configure(const SimConfig& config, const Episode& episode, uint64_t seed) {
  if (!episode.map) return {rt::StatusCode::kInvalidArgument, "episode has no world map"};
  if (config.period_ns <= 0 || config.camera_period_ns <= 0) {
    return {rt::StatusCode::kInvalidArgument, "sim periods must be positive"};
  }
  if (config.camera.views < 1 || config.camera.views > hal::CameraSpec::kMaxViews || config.camera.width_px < 2 ||
      config.camera.height_px < 2) {
    return {rt::StatusCode::kInvalidArgument, "camera: 1..12 views of at least 2x2 pixels"};
  }
  config_ = config;
  if (episode.time_limit_s > 0.0) config_.episode_limit_s = episode.time_limit_s;
  episode_ = episode;
  if (episode.seed != 0) seed = rt::derive_seed(seed, episode.seed);
  time_ns_ = 0;
  last_frame_ns_ = -1;
  frame_sequence_ = 0;
  done_ = stopped_ = finished_metrics_ = false;
  enabled_ = estop_ = false;
  fault_bits_ = 0;
  last_command_ns_ = 0;
  fault_count_ = 0;
  odometry_frozen_ = camera_frozen_ = camera_nan_ = false;

  rt::Rng setup_rng(rt::derive_seed(seed, 1));
  std::vector<PersonSpec> specs = episode_.people;
  add_background_crowd(specs, setup_rng);
  crowd_.configure(config.crowd, *episode_.map, episode_.graph.get(), episode_.regions, specs, rt::derive_seed(seed, 2),
                   episode_.flows);
  plant_.configure(config.base, episode.start);
  renderer_.configure(config.camera, config.depth_noise);
  noise_rng_.reseed(rt::derive_seed(seed, 3));
  metrics_.begin(config.metrics, episode.start, episode.goal_m, episode.shortest_path_m, config.base.radius_m);

  mission_ = hal::Mission{};
  mission_.instruction.assign(episode.instruction);
  mission_.route_hint_enabled = config.route_hint;
  if (config.route_hint) {
    for (const Point2& w : episode.route) mission_.route.push_back({w.x_m, w.y_m});
  }

  const size_t max_steps =
      static_cast<size_t>(config_.episode_limit_s * 1e9 / static_cast<double>(config.period_ns)) + 8;
  trace_ = EpisodeTrace{};
  trace_.robot.reserve(max_steps);
  trace_.collisions.reserve(max_steps);
  trace_.people.assign(crowd_.capacity(), {});
  for (auto& trail : trace_.people)
    trail.reserve(static_cast<size_t>(config_.episode_limit_s / config.trail_sample_s) + 8);
  trace_.robot.push_back(plant_.pose());
  drifted_pose_ = plant_.pose();
  next_trail_sample_s_ = 0.0;
  return rt::Status::ok();
}

void SimWorld::advance(double dt_s, const DiscreteAction* discrete, const hal::OdometrySample* measured) noexcept {
  constexpr double kForwardM = 0.25, kTurnRad = 15.0 * std::numbers::pi / 180.0;
  const double start_s = time_s();
  const hal::Pose2D before = plant_.pose();
  crowd_.step(dt_s, start_s, Point2{before.x_m, before.y_m}, config_.base.radius_m);
  MotionOutcome motion;
  if (measured != nullptr) {
    motion = plant_.follow(*measured, *episode_.map, crowd_.people());
  } else if (discrete == nullptr) {
    motion = plant_.step(dt_s, *episode_.map, crowd_.people());
  } else if (*discrete == DiscreteAction::kForward) {
    motion = plant_.move_straight(kForwardM, *episode_.map, crowd_.people());
  } else {
    plant_.rotate(*discrete == DiscreteAction::kTurnLeft ? kTurnRad : -kTurnRad);
  }
  time_ns_ += static_cast<int64_t>(std::llround(dt_s * 1e9));
  const hal::Pose2D pose = plant_.pose();
  if (config_.odometry_drift.enabled()) {  // this step's motion in the robot's frame, mis-measured
    const double c = std::cos(before.yaw_rad), s = std::sin(before.yaw_rad);
    const double dx = pose.x_m - before.x_m, dy = pose.y_m - before.y_m;
    const double scale = 1.0 + config_.odometry_drift.scale_error;
    const double forward = (c * dx + s * dy) * scale, lateral = (-s * dx + c * dy) * scale;
    const double cd = std::cos(drifted_pose_.yaw_rad), sd = std::sin(drifted_pose_.yaw_rad);
    drifted_pose_.x_m += cd * forward - sd * lateral;
    drifted_pose_.y_m += sd * forward + cd * lateral;
    drifted_pose_.yaw_rad = hal::wrap_angle(drifted_pose_.yaw_rad + hal::wrap_angle(pose.yaw_rad - before.yaw_rad) +
                                            config_.odometry_drift.yaw_bias_radps * dt_s);
  }
  const double linear = discrete ? motion.actual_m / dt_s : plant_.linear_mps();
  const double angular = discrete ? hal::wrap_angle(pose.yaw_rad - before.yaw_rad) / dt_s : plant_.angular_radps();
  metrics_.record_step(start_s, dt_s, pose, motion, linear, angular, crowd_.people());

  if (trace_.robot.size() < trace_.robot.capacity()) trace_.robot.push_back(pose);
  if ((motion.blocked_by_wall || motion.blocked_by_person) && trace_.collisions.size() < trace_.collisions.capacity()) {
    trace_.collisions.push_back({Point2{pose.x_m, pose.y_m}, motion.blocked_by_person});
  }
  // One entry per slot and sample (NaN while a flow's slot is empty), while they fit.
  if (start_s >= next_trail_sample_s_ && !trace_.people.empty() &&
      trace_.people[0].size() < trace_.people[0].capacity()) {
    for (auto& trail : trace_.people) trail.push_back(Point2{std::nan(""), std::nan("")});
    for (const PersonState& p : crowd_.people()) trace_.people[p.id].back() = p.position_m;
    next_trail_sample_s_ += config_.trail_sample_s;
  }
  if (time_s() >= config_.episode_limit_s - 1e-9) done_ = true;
}

void SimWorld::schedule_faults(const FaultInjection* faults, size_t count) noexcept {
  fault_count_ = 0;
  for (size_t i = 0; i < count && fault_count_ < faults_.size(); ++i) {
    if (is_hal_fault(faults[i].kind)) faults_[fault_count_++] = faults[i];
  }
  start_due_faults();
}

void SimWorld::start_due_faults() noexcept {
  for (size_t i = 0; i < fault_count_; ++i) {
    const FaultInjection& f = faults_[i];
    if (f.at_ns > time_ns_) continue;
    switch (f.kind) {
      case FaultKind::kOdometryFreeze:
        if (!odometry_frozen_) (void)read_odometry(frozen_odometry_);  // the last sample it will give
        odometry_frozen_ = true;
        break;
      case FaultKind::kCameraFreeze: camera_frozen_ = true; break;
      case FaultKind::kCameraNan: camera_nan_ = true; break;
      case FaultKind::kBaseEstop: estop_ = true; break;
      default: break;
    }
  }
}

hal::BaseState SimWorld::base_state() const noexcept {
  if (estop_) return hal::BaseState::kEStop;
  if (fault_bits_ != 0) return hal::BaseState::kFault;
  return enabled_ ? hal::BaseState::kEnabled : hal::BaseState::kDisabled;
}

void SimWorld::watch_base() noexcept {
  if (base_state() == hal::BaseState::kEnabled && time_ns_ - last_command_ns_ >= config_.command_timeout_ns) {
    fault_bits_ |= hal::kBaseFaultLostContact;  // latched, as the real firmware does
  }
  // Not enabled (disabled, e-stop, fault): the base ramps to zero at its own deceleration.
  if (base_state() != hal::BaseState::kEnabled) plant_.set_command(0.0, 0.0);
}

// Longer than a period (after a slip): in steps of at most one period, so people and the
// plant integrate as finely as ever (the crowd checks walls at each step's end).
void SimWorld::step(int64_t dt_ns) noexcept {
  for (int64_t left_ns = dt_ns; left_ns > 0 && !done_; left_ns -= config_.period_ns) {
    advance(static_cast<double>(std::min(left_ns, config_.period_ns)) * 1e-9, nullptr);
    start_due_faults();  // at the new time, before anything reads the HAL
    watch_base();
  }
}

void SimWorld::step_following(const hal::OdometrySample& base_odometry, int64_t dt_ns) noexcept {
  for (int64_t left_ns = dt_ns; left_ns > 0 && !done_; left_ns -= config_.period_ns) {
    advance(static_cast<double>(std::min(left_ns, config_.period_ns)) * 1e-9, nullptr, &base_odometry);
    start_due_faults();
  }
}

void SimWorld::apply_discrete_action(DiscreteAction action) noexcept {
  if (done_) return;
  if (action == DiscreteAction::kStop) {
    plant_.set_command(0.0, 0.0);
    stopped_ = done_ = true;
    return;
  }
  advance(0.25, &action);  // one HA-VLN step takes 0.25 s
}

EpisodeMetrics SimWorld::metrics() {
  if (!done_) {
    MetricsAccumulator copy = metrics_;
    return copy.finish(false, false, plant_.pose());
  }
  if (!finished_metrics_) {
    final_metrics_ = metrics_.finish(stopped_, !stopped_, plant_.pose());
    finished_metrics_ = true;
  }
  return final_metrics_;
}

rt::Status SimWorld::read_panorama(hal::PanoramaFrame& frame) noexcept {
  const int64_t due = time_ns_ / config_.camera_period_ns * config_.camera_period_ns;
  if (due <= last_frame_ns_) return {rt::StatusCode::kUnavailable, "no new panorama"};
  if (frame.spec.views != config_.camera.views || frame.depth_m[0].cols != config_.camera.width_px ||
      frame.depth_m[0].rows != config_.camera.height_px) {
    return {rt::StatusCode::kInvalidArgument, "frame not allocated for this camera"};
  }
  if (camera_frozen_) return {rt::StatusCode::kUnavailable, "no new panorama (camera frozen)"};
  renderer_.render(*episode_.map, crowd_.people(), plant_.pose(), frame, noise_rng_);
  if (camera_nan_) {
    for (int v = 0; v < frame.spec.views; ++v) frame.depth_m[static_cast<size_t>(v)].setTo(std::nanf(""));
  }
  // A real robot stamps its frames with its odometry: under drift the pose they carry is
  // the drifted one (the camera still sees from the true pose).
  if (config_.odometry_drift.enabled()) frame.pose = drifted_pose_;
  last_frame_ns_ = due;
  frame.stamp_ns = time_ns_;
  frame.sequence = ++frame_sequence_;
  return rt::Status::ok();
}

rt::Status SimWorld::enable() noexcept {
  if (estop_) return {rt::StatusCode::kUnavailable, "e-stop engaged"};
  if (fault_bits_ != 0) return {rt::StatusCode::kUnavailable, "latched fault: clear_faults() first"};
  enabled_ = true;
  last_command_ns_ = time_ns_;  // the command timeout counts from here
  return rt::Status::ok();
}

rt::Status SimWorld::disable() noexcept {
  plant_.set_command(0.0, 0.0);
  enabled_ = false;
  return rt::Status::ok();
}

rt::Status SimWorld::clear_faults() noexcept {
  fault_bits_ = 0;
  return rt::Status::ok();
}

rt::Status SimWorld::send_velocity(const hal::VelocityCommand& command) noexcept {
  if (!std::isfinite(command.linear_mps) || !std::isfinite(command.angular_radps)) {
    plant_.set_command(0.0, 0.0);
    return {rt::StatusCode::kInvalidArgument, "non-finite velocity command (base stopped)"};
  }
  if (command.stop_episode) {  // HA-VLN STOP: zero, and the episode ends (in any state)
    plant_.set_command(0.0, 0.0);
    if (!done_) stopped_ = done_ = true;
    return rt::Status::ok();
  }
  switch (base_state()) {
    case hal::BaseState::kEnabled: break;
    case hal::BaseState::kDisabled: return {rt::StatusCode::kUnavailable, "base not enabled"};
    case hal::BaseState::kEStop: return {rt::StatusCode::kUnavailable, "base in e-stop"};
    case hal::BaseState::kFault: return {rt::StatusCode::kUnavailable, "base in fault"};
    case hal::BaseState::kLost: return {rt::StatusCode::kUnavailable, "base lost"};
  }
  plant_.set_command(command.linear_mps, command.angular_radps);
  last_command_ns_ = time_ns_;
  return rt::Status::ok();
}

rt::Status SimWorld::read_status(hal::BaseStatus& out) noexcept {
  out.stamp_ns = time_ns_;
  out.state = base_state();
  out.fault_bits = fault_bits_;
  return rt::Status::ok();
}

rt::Status SimWorld::read_odometry(hal::OdometrySample& out) noexcept {
  if (odometry_frozen_) {
    out = frozen_odometry_;
    return rt::Status::ok();  // a frozen driver still answers: only the stamp tells
  }
  out.stamp_ns = time_ns_;
  out.pose = config_.odometry_drift.enabled() ? drifted_pose_ : plant_.pose();
  out.linear_mps = plant_.linear_mps();
  out.angular_radps = plant_.angular_radps();
  return rt::Status::ok();
}

}  // namespace ahead::sim
