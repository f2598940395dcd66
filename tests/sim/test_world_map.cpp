// WorldMap: free space from primitives, signed clearance, exact ray casting.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "tests/sim/sim_test_worlds.hpp"

namespace ahead::sim {
namespace {

TEST(WorldMap, RaycastHitsRoomWallsAtTheAnalyticDistance) {
  const auto map = testing::room(4.0, 3.0);
  const Point2 origin{1.3, 1.1};
  // Axis-aligned rays: exactly the distance to the wall (up to float rounding).
  EXPECT_NEAR(map->raycast(origin, Point2{1, 0}, 20).distance_m, 4.0 - 1.3, 1e-9);
  EXPECT_NEAR(map->raycast(origin, Point2{-1, 0}, 20).distance_m, 1.3, 1e-9);
  EXPECT_NEAR(map->raycast(origin, Point2{0, 1}, 20).distance_m, 3.0 - 1.1, 1e-9);
  EXPECT_NEAR(map->raycast(origin, Point2{0, -1}, 20).distance_m, 1.1, 1e-9);
  // Oblique rays: the wall plane x = 4 at distance (4 - x0) / cos(a).
  for (double a_deg : {5.0, 20.0, 33.0}) {
    const double a = a_deg * std::numbers::pi / 180;
    const RayHit hit = map->raycast(origin, Point2{std::cos(a), std::sin(a)}, 20);
    ASSERT_TRUE(hit.hit);
    EXPECT_NEAR(hit.distance_m, (4.0 - 1.3) / std::cos(a), 1e-9) << a_deg;
    EXPECT_TRUE(hit.x_face);
  }
  const RayHit short_ray = map->raycast(origin, Point2{1, 0}, 1.0);
  EXPECT_FALSE(short_ray.hit);
  EXPECT_DOUBLE_EQ(short_ray.distance_m, 1.0);
}

TEST(WorldMap, ClearanceIsSignedDistanceToTheNearestWall) {
  const auto map = testing::room(4.0, 3.0);
  EXPECT_NEAR(map->clearance_m(Point2{2.0, 1.5}), 1.5, 0.03);
  EXPECT_NEAR(map->clearance_m(Point2{0.5, 1.5}), 0.5, 0.03);
  EXPECT_NEAR(map->clearance_m(Point2{3.8, 2.9}), 0.1, 0.03);
  EXPECT_LT(map->clearance_m(Point2{-0.3, 1.5}), -0.2);
  EXPECT_LT(map->clearance_m(Point2{50, 50}), 0.0);  // outside the map is wall
  const Point2 g = map->clearance_gradient(Point2{0.3, 1.5});
  EXPECT_NEAR(g.x_m, 1.0, 0.05);  // away from the wall at x = 0
  EXPECT_NEAR(map->free_area_m2(), 12.0, 0.2);
}

TEST(WorldMap, DiscsCapsulesAndObstacles) {
  WorldMap map;
  map.begin(Point2{-2, -2}, Point2{8, 2}, 0.05);
  map.add_free_disc(Point2{0, 0}, 1.0);
  map.add_free_disc(Point2{6, 0}, 1.0);
  map.add_free_capsule(Point2{0, 0}, Point2{6, 0}, 0.5);
  map.add_obstacle_disc(Point2{0, 0}, 0.2);
  map.finish(0.0, 2.5);
  EXPECT_TRUE(map.is_free(Point2{3, 0.45}));
  EXPECT_FALSE(map.is_free(Point2{3, 0.6}));
  EXPECT_TRUE(map.is_free(Point2{0.6, 0.6}));
  EXPECT_FALSE(map.is_free(Point2{0, 0}));
  EXPECT_NEAR(map.raycast(Point2{-0.6, 0}, Point2{1, 0}, 5).distance_m, 0.4, 0.051);  // to the pillar
  const double expected_area =
      2 * std::numbers::pi * 1.0 - std::numbers::pi * 0.04 + 4.0 * 1.0 + 0.1;  // discs + corridor between
  EXPECT_NEAR(map.free_area_m2(), expected_area, 0.35);
}

}  // namespace
}  // namespace ahead::sim
