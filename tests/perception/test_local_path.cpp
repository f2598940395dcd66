// Local paths: 8 keypoints at equal arc length along the waypoint's polyline, ending at
// the waypoint, arrival times from the turns and the acceleration-limited speed.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "perception/local_path.hpp"

namespace ahead::perception {
namespace {

hal::BaseLimits limits() {
  hal::BaseLimits l;
  l.max_linear_accel_mps2 = 1.0;
  return l;
}

Waypoint along(std::initializer_list<Point2> points) {
  Waypoint w;
  for (const Point2& p : points) w.path.push_back(p);
  w.distance_m = std::hypot(w.path.back().x_m - w.path[0].x_m, w.path.back().y_m - w.path[0].y_m);
  return w;
}

TEST(LocalPath, StraightPathIsEvenlySampledWithTheSpeedProfile) {
  const LocalPlanner planner({.planned_speed_mps = 0.5, .planned_turn_radps = 1.0}, limits());
  CandidatePath path;
  planner.plan({1.0, 2.0, 0.0}, 0.0, along({{1.0, 2.0}, {3.0, 2.0}}), path);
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
  EXPECT_NEAR(path.waypoint.x_m, 3.0, 1e-12);
}

TEST(LocalPath, BentPathTurnsAtItsVertexAndEndsAtTheWaypoint) {
  const LocalPlanner planner({.planned_speed_mps = 0.5, .planned_turn_radps = 1.0}, limits());
  CandidatePath path;
  // Heading +x: 1 m east, then 1 m north (a 90 deg turn at the vertex).
  planner.plan({0, 0, 0}, 0.5, along({{0, 0}, {1, 0}, {1, 1}}), path);
  EXPECT_NEAR(path.length_m, 2.0, 1e-9);
  EXPECT_NEAR(path.keypoints[3].position.x_m, 1.0, 1e-9);  // s = 1.0: the vertex
  EXPECT_NEAR(path.keypoints[3].position.y_m, 0.0, 1e-9);
  EXPECT_NEAR(path.keypoints[7].position.y_m, 1.0, 1e-9);
  // Keypoints after the vertex include the 90 deg turn (pi/2 s at 1 rad/s).
  EXPECT_NEAR(path.keypoints[4].arrival_s - path.keypoints[3].arrival_s, std::numbers::pi / 2 + 0.25 / 0.5, 1e-9);
  for (size_t l = 1; l < kKeypoints; ++l) EXPECT_GT(path.keypoints[l].arrival_s, path.keypoints[l - 1].arrival_s);
}

TEST(LocalPath, TurnAtTheStartMeansStartingFromRest) {
  const LocalPlanner planner({.planned_speed_mps = 0.5, .planned_turn_radps = 1.0}, limits());
  CandidatePath path;
  planner.plan({0, 0, 0}, 0.4, along({{0, 0}, {-1.0, 0.0}}), path);  // straight behind
  EXPECT_NEAR(path.keypoints[0].arrival_s, std::numbers::pi + planner.travel_time_s(0.125, 0.0), 1e-9);
}

TEST(LocalPath, PathSetHasOnePathPerWaypoint) {
  const LocalPlanner planner({}, limits());
  rt::FixedVector<Waypoint, kMaxPaths> wps;
  wps.push_back(along({{1, 1}, {3, 1}}));
  wps.push_back(along({{1, 1}, {1, 2.5}}));
  PathSet set;
  build_path_set(planner, {1, 1, 0}, 0.0, 123, 7, wps, set);
  ASSERT_EQ(set.paths.size(), 2u);
  EXPECT_EQ(set.paths[1].id, 1);
  EXPECT_EQ(set.stamp_ns, 123);
  EXPECT_EQ(set.frame_sequence, 7u);
}

}  // namespace
}  // namespace ahead::perception
