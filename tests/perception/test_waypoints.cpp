// Waypoint predictor on rendered scenes: openings become candidates reachable through
// free space, NMS keeps them apart, an enclosed robot gets none, D_k reads right.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "perception/waypoint_predictor.hpp"
#include "tests/perception/perception_test_scenes.hpp"

namespace ahead::perception {
namespace {

double bearing_deg(const Waypoint& w) { return w.bearing_rad * 180 / std::numbers::pi; }

rt::FixedVector<Waypoint, kMaxPaths> predict(const sim::WorldMap& map, const hal::Pose2D& pose,
                                             WaypointPredictor* keep = nullptr) {
  const hal::PanoramaFrame frame = testing::render(map, {}, pose);
  DepthScan scan;
  scan.configure(frame.spec, {});
  scan.process(frame);
  WaypointPredictor predictor;
  rt::FixedVector<Waypoint, kMaxPaths> out;
  predictor.predict(scan, out);
  if (keep) *keep = predictor;
  return out;
}

// Every path starts at the robot, ends at its waypoint and keeps clear of the walls.
void expect_paths_through_free_space(const sim::WorldMap& map, const hal::Pose2D& pose,
                                     const rt::FixedVector<Waypoint, kMaxPaths>& out) {
  for (const Waypoint& w : out) {
    ASSERT_GE(w.path.size(), 2u);
    EXPECT_NEAR(w.path[0].x_m, pose.x_m, 1e-9);
    const double a = pose.yaw_rad + w.bearing_rad;
    EXPECT_NEAR(w.path.back().x_m, pose.x_m + w.distance_m * std::cos(a), 1e-9);
    for (size_t i = 1; i < w.path.size(); ++i) {
      for (double t = 0; t <= 1.0; t += 0.05) {
        const double x = w.path[i - 1].x_m + t * (w.path[i].x_m - w.path[i - 1].x_m);
        const double y = w.path[i - 1].y_m + t * (w.path[i].y_m - w.path[i - 1].y_m);
        EXPECT_GT(map.clearance_m(hal::Point2{x, y}), 0.08) << w.direction.c_str();
      }
    }
  }
}

TEST(WaypointPredictor, NarrowCorridorEntranceIsACandidateEvenOffItsAxis) {
  // Room [0,4] x [-2.5,2.5], a 0.65 m corridor east from x = 4, the robot 0.25 m off the
  // corridor's axis: no straight line fits, the geodesic does.
  auto map = std::make_shared<sim::WorldMap>();
  map->begin(hal::Point2{-0.5, -3}, hal::Point2{10.5, 3}, 0.05);
  map->add_free_rect(hal::Point2{0, -2.5}, hal::Point2{4, 2.5});
  map->add_free_rect(hal::Point2{4, -0.325}, hal::Point2{10, 0.325});
  map->finish(0, 2.5);
  const hal::Pose2D pose{2.8, -0.25, 0.2};
  const auto out = predict(*map, pose);
  bool into_corridor = false;
  for (const Waypoint& w : out) into_corridor |= w.path.back().x_m > 4.3;
  EXPECT_TRUE(into_corridor);
  expect_paths_through_free_space(*map, pose, out);
}

TEST(WaypointPredictor, JunctionOpeningsAndNmsSeparation) {
  // A 3 m room with exits east and north.
  auto map = std::make_shared<sim::WorldMap>();
  map->begin(hal::Point2{-8, -8}, hal::Point2{8, 8}, 0.05);
  map->add_free_rect(hal::Point2{-1.5, -1.5}, hal::Point2{1.5, 1.5});
  map->add_free_rect(hal::Point2{1.5, -0.6}, hal::Point2{7.5, 0.6});
  map->add_free_rect(hal::Point2{-0.6, 1.5}, hal::Point2{0.6, 7.5});
  map->finish(0, 2.5);
  const hal::Pose2D pose{0.0, 0.0, 0.0};
  const auto out = predict(*map, pose);
  ASSERT_GE(out.size(), 2u);
  bool east = false, north = false;
  for (const Waypoint& w : out) {
    east |= w.path.back().x_m > 1.8 && std::abs(w.path.back().y_m) < 0.6;
    north |= w.path.back().y_m > 1.8 && std::abs(w.path.back().x_m) < 0.6;
  }
  EXPECT_TRUE(east);
  EXPECT_TRUE(north);
  for (size_t i = 0; i < out.size(); ++i) {
    for (size_t j = i + 1; j < out.size(); ++j) {
      const double gap = std::abs(hal::wrap_angle(out[i].bearing_rad - out[j].bearing_rad)) * 180 / std::numbers::pi;
      const double dist = std::abs(out[i].distance_m - out[j].distance_m);
      // NMS works on the bins; a waypoint may then move to the best cell nearby (snap).
      EXPECT_TRUE(gap > 15.0 || dist > 1.25) << gap << " deg, " << dist << " m";
    }
  }
  expect_paths_through_free_space(*map, pose, out);
}

TEST(WaypointPredictor, EnclosedRobotHasNoCandidates) {
  const auto map = sim::testing::room(0.9, 0.9);  // nowhere 1 m away to go
  EXPECT_EQ(predict(*map, {0.45, 0.45, 0.0}).size(), 0u);
}

TEST(WaypointPredictor, OpenRoomFillsAllFiveSlotsAheadFirst) {
  const auto map = sim::testing::room(12, 12);
  WaypointPredictor predictor;
  const auto out = predict(*map, {6.0, 6.0, 0.0}, &predictor);
  EXPECT_EQ(out.size(), kMaxPaths);
  EXPECT_LT(std::abs(bearing_deg(out[0])), 10.0);  // the forward bias breaks the tie
  for (const auto& row : predictor.heat()) {
    for (float h : row) {
      EXPECT_GE(h, 0.0f);
      EXPECT_LE(h, 1.0f);
    }
  }
}

TEST(WaypointPredictor, DirectionText) {
  rt::FixedString<63> text;
  WaypointPredictor::describe(40 * std::numbers::pi / 180, 1.8, 3.0, 60, text);
  EXPECT_EQ(text, "forward-left, 1.8 m, towards an opening");
  WaypointPredictor::describe(-95 * std::numbers::pi / 180, 2.0, 0.4, 60, text);
  EXPECT_EQ(text, "right, 2.0 m, towards a wall");
  WaypointPredictor::describe(178 * std::numbers::pi / 180, 1.0, 3.0, 15, text);
  EXPECT_EQ(text, "back, 1.0 m, into a narrow passage");
}

}  // namespace
}  // namespace ahead::perception
