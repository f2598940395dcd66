#include "perception/local_path.hpp"

#include <algorithm>
#include <cmath>

namespace ahead::perception {

double LocalPlanner::travel_time_s(double s_m, double v0_mps) const noexcept {
  const double v = params_.planned_speed_mps;
  const double a = std::max(limits_.max_linear_accel_mps2, 1e-3);
  const double v0 = std::clamp(v0_mps, 0.0, v);
  const double ramp_s = (v * v - v0 * v0) / (2 * a);  // distance to reach the planned speed
  if (s_m <= ramp_s) return (std::sqrt(v0 * v0 + 2 * a * s_m) - v0) / a;
  return (v - v0) / a + (s_m - ramp_s) / v;
}

void LocalPlanner::plan(const hal::Pose2D& pose, double speed_mps, const Waypoint& waypoint,
                        CandidatePath& out) const noexcept {
  const double c = std::cos(pose.yaw_rad), s = std::sin(pose.yaw_rad);
  auto to_world = [&](double x, double y) { return Point2{pose.x_m + c * x - s * y, pose.y_m + s * x + c * y}; };
  const double d = waypoint.distance_m, b = waypoint.bearing_rad;
  const double wx = d * std::cos(b), wy = d * std::sin(b);  // robot frame
  out.waypoint = to_world(wx, wy);
  out.bearing_rad = b;
  out.distance_m = d;
  out.heat = waypoint.heat;
  out.free_range_m = waypoint.free_range_m;
  out.direction = waypoint.direction;

  const bool turn_first = std::abs(b) > params_.turn_in_place_rad;
  const double turn_s = turn_first ? std::abs(b) / std::max(limits_.max_angular_radps, 1e-3) : 0.0;
  const double v0 = turn_first ? 0.0 : speed_mps;
  // Dense samples of the curve (robot frame) with their arc length.
  constexpr int kSamples = 64;
  double xs[kSamples + 1], ys[kSamples + 1], arc[kSamples + 1];
  const double hx = params_.heading_handle * d;  // control point on the heading
  for (int i = 0; i <= kSamples; ++i) {
    const double t = static_cast<double>(i) / kSamples;
    if (turn_first) {
      xs[i] = t * wx;
      ys[i] = t * wy;
    } else {
      xs[i] = 2 * (1 - t) * t * hx + t * t * wx;
      ys[i] = t * t * wy;
    }
    arc[i] = i == 0 ? 0.0 : arc[i - 1] + std::hypot(xs[i] - xs[i - 1], ys[i] - ys[i - 1]);
  }
  out.length_m = arc[kSamples];
  // Keypoints l = 1..L at arc length l / L of the path.
  int seg = 1;
  for (size_t l = 0; l < kKeypoints; ++l) {
    const double target = out.length_m * static_cast<double>(l + 1) / static_cast<double>(kKeypoints);
    while (seg < kSamples && arc[seg] < target) ++seg;
    const double span = arc[seg] - arc[seg - 1];
    const double f = span > 1e-12 ? (target - arc[seg - 1]) / span : 0.0;
    Keypoint& k = out.keypoints[l];
    k.position = to_world(xs[seg - 1] + f * (xs[seg] - xs[seg - 1]), ys[seg - 1] + f * (ys[seg] - ys[seg - 1]));
    k.s_m = target;
    k.arrival_s = turn_s + travel_time_s(target, v0);
  }
}

void build_path_set(const LocalPlanner& planner, const hal::Pose2D& pose, double speed_mps, int64_t stamp_ns,
                    uint64_t frame_sequence, const rt::FixedVector<Waypoint, kMaxPaths>& waypoints, PathSet& out) noexcept {
  out.stamp_ns = stamp_ns;
  out.frame_sequence = frame_sequence;
  out.origin = pose;
  out.paths.clear();
  for (size_t k = 0; k < waypoints.size(); ++k) {
    CandidatePath path;
    path.id = static_cast<uint8_t>(k);
    planner.plan(pose, speed_mps, waypoints[k], path);
    out.paths.push_back(path);
  }
}

}  // namespace ahead::perception
