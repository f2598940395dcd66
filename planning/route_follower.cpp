#include "planning/route_follower.hpp"

#include <algorithm>
#include <cmath>

namespace ahead::planning {

void RouteFollower::reset(const hal::Mission& mission) noexcept {
  route_ = mission.route_hint_enabled ? mission.route : hal::Mission::RouteStorage{};
  index_ = 0;
}

hal::VelocityCommand RouteFollower::step(const hal::OdometrySample& odometry) noexcept {
  hal::VelocityCommand cmd;
  cmd.stamp_ns = odometry.stamp_ns;
  if (route_.empty()) {
    cmd.stop_episode = true;  // nothing to follow
    return cmd;
  }
  const hal::Pose2D& pose = odometry.pose;
  auto distance_to = [&](size_t i) { return std::hypot(route_[i].x_m - pose.x_m, route_[i].y_m - pose.y_m); };
  while (index_ + 1 < route_.size() && distance_to(index_) < params_.waypoint_reached_m) ++index_;
  if (index_ + 1 == route_.size() && distance_to(index_) < params_.stop_distance_m) {
    cmd.stop_episode = true;
    return cmd;
  }
  const hal::Point2& target = route_[index_];
  const double error = hal::wrap_angle(std::atan2(target.y_m - pose.y_m, target.x_m - pose.x_m) - pose.yaw_rad);
  cmd.angular_radps = std::clamp(params_.heading_gain * error, -params_.max_angular_radps, params_.max_angular_radps);
  if (std::abs(error) < params_.turn_in_place_rad) {
    // Slow down on the final approach so the stop lands close to the goal.
    const double approach = index_ + 1 == route_.size() ? std::min(1.0, distance_to(index_) / 1.0) : 1.0;
    cmd.linear_mps = params_.cruise_mps * std::cos(error) * std::max(approach, 0.3);
  }
  return cmd;
}

}  // namespace ahead::planning
