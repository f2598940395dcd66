#include "planning/safety_reflex.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace ahead::planning {
namespace {
// Where the commanded motion puts the robot t seconds from now (arc midpoint heading).
void swept_position(const hal::Pose2D& pose, const hal::VelocityCommand& command, double t, double& x, double& y) {
  const double yaw = pose.yaw_rad + command.angular_radps * t;
  x = pose.x_m + command.linear_mps * t * std::cos(0.5 * (pose.yaw_rad + yaw));
  y = pose.y_m + command.linear_mps * t * std::sin(0.5 * (pose.yaw_rad + yaw));
}
}  // namespace

bool SafetyReflex::should_stop(const perception::Sogm& sogm, const perception::TrackSet& tracks,
                               const perception::DetectionList& detections, const hal::Pose2D& pose,
                               const hal::VelocityCommand& command) const noexcept {
  // Forward and reverse alike (the executor may back up a little).
  if (std::abs(command.linear_mps) < params_.min_speed_mps) return false;
  constexpr auto n = static_cast<int32_t>(perception::Sogm::kN);
  const double people_r = params_.robot_radius_m + params_.person_radius_m;
  const auto cells_per_person = static_cast<float>(
      kSogmCellM * kSogmCellM / (std::numbers::pi * params_.person_radius_m * params_.person_radius_m));
  // Tracked people, who may be walking into the robot: hold unless the robot can still
  // stop short of them. If it keeps the command one more reaction_s and then brakes at
  // brake_mps2, where is it while they keep their velocity, until it stands (plus the
  // tracks' lag)? A person reaching a robot that stands is no collision.
  const double v = std::abs(command.linear_mps), brake_s = v / params_.brake_mps2;
  const double direction = command.linear_mps < 0.0 ? -1.0 : 1.0;
  const double until_s = params_.reaction_s + brake_s + params_.track_lag_s;
  for (int i = 1; i <= 2 * params_.samples; ++i) {
    const double t = until_s * i / (2 * params_.samples);
    const double braking_s = std::clamp(t - params_.reaction_s, 0.0, brake_s);
    const double travelled_m = direction * (v * std::min(t, params_.reaction_s) + v * braking_s -
                                            0.5 * params_.brake_mps2 * braking_s * braking_s);
    const double mid_yaw = pose.yaw_rad + 0.5 * command.angular_radps * std::min(t, params_.reaction_s + brake_s);
    const double x = pose.x_m + travelled_m * std::cos(mid_yaw), y = pose.y_m + travelled_m * std::sin(mid_yaw);
    const double ahead_s = t + static_cast<double>(sogm.stamp_ns - tracks.stamp_ns) * 1e-9;
    for (const perception::Track& track : tracks.tracks) {
      const double px = track.position.x_m + track.velocity_mps.x_m * ahead_s;
      const double py = track.position.y_m + track.velocity_mps.y_m * ahead_s;
      const double contact = params_.robot_radius_m + track.radius_m + params_.track_margin_m;
      // Only when the robot's own motion brings it closer to where the person will be
      // (standing still or backing away from someone is always allowed).
      const double gap = std::hypot(px - x, py - y);
      if (gap < contact && gap < std::hypot(px - pose.x_m, py - pose.y_m)) return true;
    }
  }
  // The forecast's people inside the disc at (x, y), in persons.
  auto people_at = [&](double x, double y) {
    float people = 0.0f;
    for (int32_t iy = perception::lattice_index(y - people_r); iy <= perception::lattice_index(y + people_r); ++iy) {
      for (int32_t ix = perception::lattice_index(x - people_r); ix <= perception::lattice_index(x + people_r); ++ix) {
        const int32_t col = ix - sogm.origin.ix, row = iy - sogm.origin.iy;
        if (col < 0 || row < 0 || col >= n || row >= n) continue;
        const double dx = perception::lattice_center_m(ix) - x, dy = perception::lattice_center_m(iy) - y;
        if (dx * dx + dy * dy > people_r * people_r) continue;
        const size_t cell = static_cast<size_t>(row * n + col);
        people += sogm.movable[0][cell] + sogm.dynamic[0][cell];
      }
    }
    return people * cells_per_person;
  };
  const float people_here = command.linear_mps < 0.0 ? people_at(pose.x_m, pose.y_m) : 0.0f;
  for (int i = 1; i <= params_.samples; ++i) {
    const double t = params_.horizon_s * i / params_.samples;
    double x, y;
    swept_position(pose, command, t, x, y);
    for (const perception::Detection& d : detections) {
      const double contact = params_.robot_radius_m + d.radius_m + params_.track_margin_m;
      const double gap = std::hypot(d.position.x_m - x, d.position.y_m - y);
      if (gap < contact && gap < std::hypot(d.position.x_m - pose.x_m, d.position.y_m - pose.y_m)) return true;
    }
    // Backing up: only into more people than where the robot is (backing away from
    // someone in front is allowed, as for the tracks and detections).
    const float people = people_at(x, y);
    if (people >= params_.people_threshold && (command.linear_mps > 0.0 || people > people_here)) return true;
  }
  return false;
}

bool SafetyReflex::near_contact(const perception::DepthScan& scan, const hal::Pose2D& pose,
                                const hal::VelocityCommand& command) const noexcept {
  if (std::abs(command.linear_mps) < params_.min_speed_mps) return false;
  const double reach = params_.robot_radius_m + params_.near_margin_m;
  // Returns farther than this cannot come within reach (the scan may be a frame old).
  const double relevant = reach + std::abs(command.linear_mps) * params_.near_horizon_s + 0.2;
  const hal::Pose2D& seen_from = scan.pose();
  const auto& near = scan.near_range_m();
  for (size_t b = 0; b < near.size(); ++b) {
    if (near[b] > relevant) continue;
    const double a =
        seen_from.yaw_rad + static_cast<double>(b) * 2.0 * std::numbers::pi / static_cast<double>(near.size());
    const double qx = seen_from.x_m + near[b] * std::cos(a), qy = seen_from.y_m + near[b] * std::sin(a);
    const double now = std::hypot(qx - pose.x_m, qy - pose.y_m);
    for (int i = 1; i <= params_.samples; ++i) {
      double x, y;
      swept_position(pose, command, params_.near_horizon_s * i / params_.samples, x, y);
      const double gap = std::hypot(qx - x, qy - y);
      if (gap < reach && gap < now) return true;
    }
  }
  return false;
}

}  // namespace ahead::planning
