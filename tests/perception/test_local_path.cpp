// Local paths: 8 keypoints at equal arc length ending at the waypoint, arrival times
// from the acceleration-limited speed profile, turn in place for large bearings.
#include <gtest/gtest.h>

#include <cmath>

#include "perception/local_path.hpp"

namespace ahead::perception {
namespace {

hal::BaseLimits limits() {
  hal::BaseLimits l;
  l.max_linear_accel_mps2 = 1.0;
  l.max_angular_radps = 1.0;
  return l;
}

Waypoint waypoint(double bearing_deg, double distance) {
  Waypoint w;
  w.bearing_rad = bearing_deg * M_PI / 180;
  w.distance_m = distance;
  return w;
}

TEST(LocalPath, StraightAheadPathIsEvenlySampled) {
  const LocalPlanner planner({.planned_speed_mps = 0.5}, limits());
  CandidatePath path;
  planner.plan({1.0, 2.0, 0.0}, 0.0, waypoint(0, 2.0), path);
  EXPECT_NEAR(path.length_m, 2.0, 1e-9);
  for (size_t l = 0; l < kKeypoints; ++l) {
    EXPECT_NEAR(path.keypoints[l].position.x_m, 1.0 + 0.25 * (l + 1), 1e-9);
    EXPECT_NEAR(path.keypoints[l].position.y_m, 2.0, 1e-9);
    EXPECT_NEAR(path.keypoints[l].s_m, 0.25 * (l + 1), 1e-9);
  }
  // 0.125 m to reach 0.5 m/s (0.5 s), then cruise: 2 m takes 0.5 + 1.875 / 0.5 s.
  EXPECT_NEAR(path.keypoints.back().arrival_s, 0.5 + 1.875 / 0.5, 1e-9);
  EXPECT_NEAR(planner.travel_time_s(0.125, 0.0), 0.5, 1e-9);
  EXPECT_NEAR(planner.travel_time_s(1.0, 0.5), 2.0, 1e-9);  // already at speed
}

TEST(LocalPath, CurvedPathLeavesAlongTheHeadingAndEndsAtTheWaypoint) {
  const LocalPlanner planner({}, limits());
  CandidatePath path;
  const hal::Pose2D pose{0.0, 0.0, M_PI / 2};
  planner.plan(pose, 0.3, waypoint(40, 2.0), path);
  const Keypoint& last = path.keypoints.back();
  const double a = M_PI / 2 + 40 * M_PI / 180;
  EXPECT_NEAR(last.position.x_m, 2.0 * std::cos(a), 1e-9);
  EXPECT_NEAR(last.position.y_m, 2.0 * std::sin(a), 1e-9);
  EXPECT_GT(path.length_m, 2.0);  // a curve is longer than the chord
  // The first keypoint lies close to the heading line (x ~ 0 for a +y heading).
  EXPECT_LT(std::abs(path.keypoints[0].position.x_m), 0.1);
  for (size_t l = 1; l < kKeypoints; ++l) {
    EXPECT_GT(path.keypoints[l].arrival_s, path.keypoints[l - 1].arrival_s);
    EXPECT_GT(path.keypoints[l].s_m, path.keypoints[l - 1].s_m);
  }
}

TEST(LocalPath, LargeBearingTurnsInPlaceFirst) {
  const LocalPlanner planner({.planned_speed_mps = 0.5}, limits());
  CandidatePath path;
  planner.plan({0, 0, 0}, 0.4, waypoint(120, 1.0), path);
  const double turn_s = 120 * M_PI / 180 / 1.0;
  EXPECT_NEAR(path.keypoints[0].arrival_s, turn_s + planner.travel_time_s(0.125, 0.0), 1e-9);
  EXPECT_NEAR(path.length_m, 1.0, 1e-9);  // then straight
}

TEST(LocalPath, PathSetHasOnePathPerWaypoint) {
  const LocalPlanner planner({}, limits());
  rt::FixedVector<Waypoint, kMaxPaths> wps;
  wps.push_back(waypoint(0, 2));
  wps.push_back(waypoint(90, 1.5));
  PathSet set;
  build_path_set(planner, {1, 1, 0}, 0.0, 123, 7, wps, set);
  ASSERT_EQ(set.paths.size(), 2u);
  EXPECT_EQ(set.paths[1].id, 1);
  EXPECT_EQ(set.stamp_ns, 123);
  EXPECT_EQ(set.frame_sequence, 7u);
}

}  // namespace
}  // namespace ahead::perception
