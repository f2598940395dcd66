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
  out.waypoint = waypoint.path.empty() ? Point2{pose.x_m, pose.y_m} : waypoint.path.back();
  out.bearing_rad = waypoint.bearing_rad;
  out.distance_m = waypoint.distance_m;
  out.heat = waypoint.heat;
  out.free_range_m = waypoint.free_range_m;
  out.direction = waypoint.direction;
  const Polyline& poly = waypoint.path;
  const size_t n = poly.size();
  // Arc length and the time spent turning before each vertex's segment.
  std::array<double, kMaxPathVertices> arc{}, turn_before{};
  double heading = pose.yaw_rad, turning = 0.0;
  for (size_t i = 1; i < n; ++i) {
    const double dx = poly[i].x_m - poly[i - 1].x_m, dy = poly[i].y_m - poly[i - 1].y_m;
    arc[i] = arc[i - 1] + std::hypot(dx, dy);
    const double dir = std::atan2(dy, dx);
    turning += std::abs(hal::wrap_angle(dir - heading)) / std::max(params_.planned_turn_radps, 1e-3);
    turn_before[i] = turning;
    heading = dir;
  }
  out.length_m = n > 1 ? arc[n - 1] : 0.0;
  // A turn at the start means starting from rest.
  const double v0 = n > 1 && turn_before[1] > 0.3 ? 0.0 : speed_mps;
  size_t seg = 1;
  for (size_t l = 0; l < kKeypoints; ++l) {
    const double target = out.length_m * static_cast<double>(l + 1) / static_cast<double>(kKeypoints);
    while (seg + 1 < n && arc[seg] < target) ++seg;
    Keypoint& k = out.keypoints[l];
    if (n < 2) {
      k = {{pose.x_m, pose.y_m}, 0.0, 0.0};
      continue;
    }
    const double span = arc[seg] - arc[seg - 1];
    const double f = span > 1e-12 ? std::clamp((target - arc[seg - 1]) / span, 0.0, 1.0) : 0.0;
    k.position = {poly[seg - 1].x_m + f * (poly[seg].x_m - poly[seg - 1].x_m),
                  poly[seg - 1].y_m + f * (poly[seg].y_m - poly[seg - 1].y_m)};
    k.s_m = target;
    k.arrival_s = turn_before[seg] + travel_time_s(target, v0);
  }
}

Point2 path_direction(const CandidatePath& path, size_t l, double fallback_yaw_rad) noexcept {
  const Point2& before = path.keypoints[l == 0 ? 0 : l - 1].position;
  const Point2& after = path.keypoints[std::min(l + 1, kKeypoints - 1)].position;
  const double dx = after.x_m - before.x_m, dy = after.y_m - before.y_m, length = std::hypot(dx, dy);
  if (length < 1e-6) return {std::cos(fallback_yaw_rad), std::sin(fallback_yaw_rad)};
  return {dx / length, dy / length};
}

void measure_lateral_free_space(const LocalGrid& grid, const hal::Pose2D& pose, CandidatePath& path) noexcept {
  for (size_t l = 0; l < kKeypoints; ++l) {
    Keypoint& k = path.keypoints[l];
    const Point2 u = path_direction(path, l, pose.yaw_rad);
    auto free_towards = [&](double side) {  // side +1: left (the normal (-uy, ux)), -1: right
      double free = 0.0;
      for (double d = kSogmCellM * 0.5; d <= kLateralFreeMaxM + 1e-9; d += kSogmCellM * 0.5) {
        if (!grid.traversable(k.position.x_m - side * u.y_m * d, k.position.y_m + side * u.x_m * d)) break;
        free = d;
      }
      return free;
    };
    k.free_left_m = free_towards(1.0);
    k.free_right_m = free_towards(-1.0);
  }
}

void build_path_set(const LocalPlanner& planner, const hal::Pose2D& pose, double speed_mps, int64_t stamp_ns,
                    uint64_t frame_sequence, const rt::FixedVector<Waypoint, kMaxPaths>& waypoints,
                    PathSet& out) noexcept {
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
