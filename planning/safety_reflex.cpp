#include "planning/safety_reflex.hpp"

#include <algorithm>
#include <cmath>

namespace ahead::planning {

bool SafetyReflex::should_stop(const perception::Sogm& sogm, const perception::TrackSet& tracks,
                               const perception::DetectionList& detections, const hal::Pose2D& pose,
                               const hal::VelocityCommand& command) const noexcept {
  if (command.linear_mps < params_.min_speed_mps) return false;
  constexpr auto n = static_cast<int32_t>(perception::Sogm::kN);
  const double people_r = params_.robot_radius_m + params_.person_radius_m;
  const auto cells_per_person = static_cast<float>(kSogmCellM * kSogmCellM /
                                                   (M_PI * params_.person_radius_m * params_.person_radius_m));
  for (int i = 1; i <= params_.samples; ++i) {
    const double t = params_.horizon_s * i / params_.samples;
    const double yaw = pose.yaw_rad + command.angular_radps * t;
    const double x = pose.x_m + command.linear_mps * t * std::cos(0.5 * (pose.yaw_rad + yaw));
    const double y = pose.y_m + command.linear_mps * t * std::sin(0.5 * (pose.yaw_rad + yaw));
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
    for (const perception::Detection& d : detections) {
      const double contact = params_.robot_radius_m + d.radius_m + params_.track_margin_m;
      const double gap = std::hypot(d.position.x_m - x, d.position.y_m - y);
      if (gap < contact && gap < std::hypot(d.position.x_m - pose.x_m, d.position.y_m - pose.y_m)) return true;
    }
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
    if (people * cells_per_person >= params_.people_threshold) return true;
  }
  return false;
}

}  // namespace ahead::planning
