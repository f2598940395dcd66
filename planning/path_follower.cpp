#include "planning/path_follower.hpp"

#include <algorithm>
#include <cmath>

namespace ahead::planning {

void PathFollower::start(const perception::CandidatePath& path) noexcept {
  path_ = path;
  next_ = 0;
  elapsed_s_ = 0.0;
  active_ = true;
}

hal::VelocityCommand PathFollower::step(const hal::OdometrySample& odometry, double dt_s, bool& done,
                                        bool& blocked) noexcept {
  hal::VelocityCommand cmd;
  cmd.stamp_ns = odometry.stamp_ns;
  done = blocked = false;
  if (!active_) {
    done = true;
    return cmd;
  }
  elapsed_s_ += dt_s;
  const hal::Pose2D& pose = odometry.pose;
  auto distance = [&](size_t i) {
    return std::hypot(path_.keypoints[i].position.x_m - pose.x_m, path_.keypoints[i].position.y_m - pose.y_m);
  };
  while (next_ + 1 < kKeypoints && distance(next_) < params_.lookahead_m) ++next_;
  if (next_ + 1 == kKeypoints && distance(next_) < params_.reached_m) {
    done = true;
    active_ = false;
    return cmd;
  }
  if (elapsed_s_ > params_.timeout_s) {
    done = blocked = true;
    active_ = false;
    return cmd;
  }
  const auto& target = path_.keypoints[next_].position;
  const double error = hal::wrap_angle(std::atan2(target.y_m - pose.y_m, target.x_m - pose.x_m) - pose.yaw_rad);
  cmd.angular_radps = std::clamp(params_.heading_gain * error, -limits_.max_angular_radps, limits_.max_angular_radps);
  if (std::abs(error) < params_.turn_in_place_rad) {
    cmd.linear_mps = std::min(params_.cruise_mps * std::cos(error), limits_.max_linear_mps);
  }
  return cmd;
}

}  // namespace ahead::planning
