// Hand-built planner inputs for the planning unit tests: candidate paths through given
// points (keypoints evenly spaced along the polyline, as perception's local planner
// makes them), risk events on them, options and decision contexts, SOGM blobs.
#pragma once

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <memory>
#include <vector>

#include "hal/mission.hpp"
#include "perception/sogm.hpp"
#include "planning/decision.hpp"
#include "planning/risk_compiler.hpp"

namespace ahead::planning::test {

// A path from `from` through the polyline `points` (world frame), kKeypoints keypoints
// at equal arc length, the last at the end; arrival times at speed_mps.
inline perception::CandidatePath path_through(const hal::Pose2D& from, std::initializer_list<hal::Point2> points,
                                              const char* direction = "ahead", double speed_mps = 0.5) {
  std::vector<hal::Point2> poly{{from.x_m, from.y_m}};
  poly.insert(poly.end(), points.begin(), points.end());
  std::vector<double> arc(poly.size(), 0.0);
  for (size_t i = 1; i < poly.size(); ++i) {
    arc[i] = arc[i - 1] + std::hypot(poly[i].x_m - poly[i - 1].x_m, poly[i].y_m - poly[i - 1].y_m);
  }
  perception::CandidatePath path;
  path.length_m = arc.back();
  size_t seg = 1;
  for (size_t l = 0; l < kKeypoints; ++l) {
    const double target = path.length_m * static_cast<double>(l + 1) / static_cast<double>(kKeypoints);
    while (seg + 1 < poly.size() && arc[seg] < target) ++seg;
    const double span = arc[seg] - arc[seg - 1];
    const double f = span > 1e-12 ? std::clamp((target - arc[seg - 1]) / span, 0.0, 1.0) : 0.0;
    perception::Keypoint& k = path.keypoints[l];
    k.position = {poly[seg - 1].x_m + f * (poly[seg].x_m - poly[seg - 1].x_m),
                  poly[seg - 1].y_m + f * (poly[seg].y_m - poly[seg - 1].y_m)};
    k.s_m = target;
    k.arrival_s = target / speed_mps;
  }
  path.waypoint = path.keypoints[kKeypoints - 1].position;
  path.distance_m = std::hypot(path.waypoint.x_m - from.x_m, path.waypoint.y_m - from.y_m);
  path.bearing_rad =
      hal::wrap_angle(std::atan2(path.waypoint.y_m - from.y_m, path.waypoint.x_m - from.x_m) - from.yaw_rad);
  path.direction.assign(direction);
  return path;
}

// A straight path of length_m from `from` along world heading heading_rad.
inline perception::CandidatePath straight_path(const hal::Pose2D& from, double heading_rad, double length_m,
                                               const char* direction = "ahead") {
  return path_through(
      from, {{from.x_m + length_m * std::cos(heading_rad), from.y_m + length_m * std::sin(heading_rad)}}, direction);
}

// A risk event over keypoints [s0, s1] and forecast steps [t0, t1] (inclusive), with the
// compiler's conventions: times are the steps' times, arc lengths the keypoints'.
inline RiskEvent event_on(const perception::CandidatePath& path, uint8_t id, RiskLevel level, ObstacleSource source,
                          uint8_t s0, uint8_t s1, uint8_t t0, uint8_t t1) {
  RiskEvent e;
  e.id = id;
  e.level = level;
  e.source = source;
  e.s_start = s0;
  e.s_end = s1;
  e.s_start_m = static_cast<float>(path.keypoints[s0].s_m);
  e.s_end_m = static_cast<float>(path.keypoints[s1].s_m);
  e.t_start = t0;
  e.t_end = t1;
  e.t_start_s = static_cast<float>(perception::Sogm::step_time_s(t0));
  e.t_end_s = static_cast<float>(perception::Sogm::step_time_s(t1));
  e.peak = 0.9f;
  describe_event(e, e.description);
  return e;
}

inline PathOption option_of(const perception::CandidatePath& path, RiskLevel level = RiskLevel::kNone,
                            std::initializer_list<RiskEvent> events = {}) {
  PathOption o;
  o.path = path;
  o.summary.level = level;
  o.summary.level_probability[static_cast<size_t>(level)] = 1.0f;
  for (const RiskEvent& e : events) {
    o.events.push_back(e);
    o.summary.sources[static_cast<size_t>(e.source)] = true;
  }
  return o;
}

inline DecisionContext context_at(uint64_t id, const hal::Pose2D& pose, std::initializer_list<PathOption> options) {
  DecisionContext ctx;
  ctx.id = id;
  ctx.stamp_ns = static_cast<int64_t>(id) * 1'000'000'000;
  ctx.pose = pose;
  for (const PathOption& o : options) ctx.options.push_back(o);
  return ctx;
}

inline hal::Mission mission_to(std::initializer_list<hal::Point2> route, const char* instruction = "Go to the goal.") {
  hal::Mission m;
  m.instruction.assign(instruction);
  for (const hal::Point2& w : route) m.route.push_back(w);
  return m;
}

// An empty SOGM window centred on (x, y), stamped at stamp_ns.
inline std::unique_ptr<perception::Sogm> empty_sogm(double x_m = 0.0, double y_m = 0.0, int64_t stamp_ns = 0) {
  auto sogm = std::make_unique<perception::Sogm>();
  sogm->origin = perception::GridWindow<perception::Sogm::kN>::centred_on(x_m, y_m);
  sogm->stamp_ns = stamp_ns;
  return sogm;
}

// Adds a disc of people occupancy (radius_m, value) at forecast step `step` to the
// dynamic (moving) or movable (standing) channel; returns the number of cells touched.
inline size_t stamp_person(perception::Sogm& sogm, size_t step, double x_m, double y_m, float value = 1.0f,
                           bool moving = true, double radius_m = 0.25) {
  size_t cells = 0;
  auto& layer = moving ? sogm.dynamic[step] : sogm.movable[step];
  for (size_t row = 0; row < perception::Sogm::kN; ++row) {
    for (size_t col = 0; col < perception::Sogm::kN; ++col) {
      const double cx = perception::lattice_center_m(sogm.origin.ix + static_cast<int32_t>(col));
      const double cy = perception::lattice_center_m(sogm.origin.iy + static_cast<int32_t>(row));
      if (std::hypot(cx - x_m, cy - y_m) > radius_m) continue;
      layer[row * perception::Sogm::kN + col] = value;
      ++cells;
    }
  }
  return cells;
}

}  // namespace ahead::planning::test
