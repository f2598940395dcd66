#include "sim_hal/metrics.hpp"

#include <algorithm>
#include <cmath>

namespace ahead::sim {

void MetricsAccumulator::begin(const MetricsParams& params, const hal::Pose2D& start, const Point2& goal_m,
                               double shortest_path_m, double robot_radius_m) {
  params_ = params;
  goal_m_ = goal_m;
  robot_radius_m_ = robot_radius_m;
  metrics_ = EpisodeMetrics{};
  metrics_.shortest_path_m = shortest_path_m;
  metrics_.NE_m = norm(Point2{start.x_m, start.y_m} - goal_m);
  window_ = -1;
  window_wall_ = window_human_ = window_contact_ = false;
  intimate_s_ = personal_s_ = 0.0;
}

void MetricsAccumulator::close_window() noexcept {
  if (window_wall_ || window_human_) ++metrics_.collisions;
  if (window_human_) ++metrics_.collisions_human;
  if (window_wall_) ++metrics_.collisions_wall;
  if (window_contact_) ++metrics_.contacts_human;
  window_wall_ = window_human_ = window_contact_ = false;
}

void MetricsAccumulator::record_step(double start_time_s, double dt_s, const hal::Pose2D& pose,
                                     const MotionOutcome& motion, double linear_mps, double angular_radps,
                                     std::span<const PersonState> people) noexcept {
  const auto window = static_cast<int64_t>(std::floor(start_time_s / params_.collision_window_s + 1e-9));
  if (window != window_) {
    if (window_ >= 0) close_window();
    window_ = window;
  }
  window_wall_ |= motion.blocked_by_wall;
  window_human_ |= motion.blocked_by_person;

  double gap = std::numeric_limits<double>::infinity();
  const Point2 p{pose.x_m, pose.y_m};
  for (const PersonState& person : people) {
    gap = std::min(gap, norm(p - person.position_m) - person.radius_m - robot_radius_m_);
  }
  if (gap < 1e-6) window_contact_ = true;
  gap = std::max(gap, 0.0);
  metrics_.min_human_dist_m = std::min(metrics_.min_human_dist_m, gap);
  if (gap < params_.intimate_zone_m) intimate_s_ += dt_s;
  if (gap < params_.personal_zone_m) personal_s_ += dt_s;

  metrics_.path_length_m += motion.actual_m;
  if (std::abs(linear_mps) < params_.wait_speed_mps && std::abs(angular_radps) < params_.wait_yaw_rate_radps) {
    metrics_.wait_time_s += dt_s;
  }
  metrics_.time_s = start_time_s + dt_s;
}

EpisodeMetrics MetricsAccumulator::finish(bool stopped, bool timed_out, const hal::Pose2D& final_pose) {
  if (window_ >= 0) close_window();
  window_ = -1;
  EpisodeMetrics& m = metrics_;
  m.stopped = stopped;
  m.timed_out = timed_out;
  m.NE_m = norm(Point2{final_pose.x_m, final_pose.y_m} - goal_m_);
  m.steps = m.time_s / params_.step_equivalent_s;
  const bool arrived = stopped && m.NE_m <= params_.success_distance_m;
  m.success = arrived && m.collisions == 0;
  m.success_h = arrived && m.collisions_human == 0;
  m.SPL = m.success ? m.shortest_path_m / std::max({m.path_length_m, m.shortest_path_m, 1e-9}) : 0.0;
  if (m.time_s > 0) {
    m.intimate_frac = intimate_s_ / m.time_s;
    m.personal_frac = personal_s_ / m.time_s;
  }
  return m;
}

}  // namespace ahead::sim
