// Base plant: kinematics within limits, sliding along walls, stopping at people.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "sim_hal/base_plant.hpp"
#include "tests/sim/sim_test_worlds.hpp"

namespace ahead::sim {
namespace {

hal::BaseLimits limits() {
  hal::BaseLimits l;
  l.max_linear_mps = 0.5;
  l.max_linear_accel_mps2 = 1.0;
  return l;
}

TEST(BasePlant, AcceleratesWithinLimitsAndIntegratesStraightMotion) {
  const auto map = testing::room(10, 4);
  BasePlant plant;
  plant.configure(limits(), {1.0, 2.0, 0.0});
  plant.set_command(2.0, 0.0);  // above the speed limit
  double travelled = 0;
  for (int i = 0; i < 20; ++i) travelled += plant.step(0.05, *map, {}).actual_m;
  // Speed rises 0.05 m/s per step (1 m/s^2) to 0.5 m/s in 10 steps, each step moving
  // at its new speed: 0.05 * 0.05 * (1 + ... + 10) + 10 * 0.5 * 0.05 = 0.3875 m.
  EXPECT_NEAR(travelled, 0.3875, 1e-9);
  EXPECT_NEAR(plant.pose().x_m, 1.3875, 1e-9);
  EXPECT_NEAR(plant.pose().y_m, 2.0, 1e-12);
  EXPECT_DOUBLE_EQ(plant.linear_mps(), 0.5);
}

TEST(BasePlant, ArcIntegrationIsExact) {
  const auto map = testing::room(10, 10);
  hal::BaseLimits l = limits();
  l.max_linear_accel_mps2 = 100;
  l.max_angular_accel_radps2 = 100;
  BasePlant plant;
  plant.configure(l, {5.0, 3.0, 0.0});
  plant.set_command(0.5, 0.5);  // circle of radius 1 m around (5, 4)
  plant.step(0.05, *map, {});   // reach the speed
  const hal::Pose2D p0 = plant.pose();
  for (int i = 0; i < 40; ++i) plant.step(0.05, *map, {});
  const hal::Pose2D p1 = plant.pose();
  const Point2 center{p0.x_m - std::sin(p0.yaw_rad), p0.y_m + std::cos(p0.yaw_rad)};
  EXPECT_NEAR(norm(Point2{p1.x_m, p1.y_m} - center), 1.0, 1e-9);
  EXPECT_NEAR(hal::wrap_angle(p1.yaw_rad - p0.yaw_rad), 1.0, 1e-9);
}

TEST(BasePlant, SlidesAlongAWallAndReportsTheBlock) {
  const auto map = testing::room(10, 4);
  BasePlant plant;
  plant.configure(limits(), {5.0, 3.85, std::numbers::pi / 4});  // heading into the wall y = 4 at 45 deg
  plant.set_command(0.5, 0.0);
  MotionOutcome last;
  for (int i = 0; i < 20; ++i) last = plant.step(0.05, *map, {});
  EXPECT_TRUE(last.blocked_by_wall);
  EXPECT_GT(last.actual_m, 0.2 * last.commanded_m);  // it slides, it does not stop
  EXPECT_LT(last.actual_m, last.commanded_m);
  EXPECT_GT(plant.pose().x_m, 5.1);
  EXPECT_GE(map->clearance_m(Point2{plant.pose().x_m, plant.pose().y_m}), 0.1 - 1e-3);
}

TEST(BasePlant, StopsAtAPersonButMayBackAway) {
  const auto map = testing::room(10, 4);
  PersonState person;
  person.position_m = Point2{2.0, 2.0};
  person.radius_m = 0.25;
  BasePlant plant;
  plant.configure(limits(), {1.6, 2.0, 0.0});  // 0.05 m gap
  plant.set_command(0.5, 0.0);
  MotionOutcome out;
  for (int i = 0; i < 10; ++i) out = plant.step(0.05, *map, std::span<const PersonState>(&person, 1));
  EXPECT_TRUE(out.blocked_by_person);
  EXPECT_EQ(out.blocking_person, 0);
  EXPECT_LT(plant.pose().x_m, 1.66);
  EXPECT_GE(norm(Point2{plant.pose().x_m, plant.pose().y_m} - person.position_m), 0.35 - 1e-9);
  // Backing away is never blocked.
  plant.configure(limits(), plant.pose());
  plant.set_command(-0.1, 0.0);
  out = plant.step(0.05, *map, std::span<const PersonState>(&person, 1));
  EXPECT_FALSE(out.blocked_by_person);
}

TEST(BasePlant, DiscreteForwardMovesExactlyOrIsBlocked) {
  const auto map = testing::room(10, 4);
  BasePlant plant;
  plant.configure(limits(), {5.0, 2.0, std::numbers::pi / 2});
  MotionOutcome out = plant.move_straight(0.25, *map, {});
  EXPECT_FALSE(out.blocked_by_wall);
  EXPECT_NEAR(plant.pose().y_m, 2.25, 1e-9);
  plant.configure(limits(), {5.0, 3.8, std::numbers::pi / 2});
  out = plant.move_straight(0.25, *map, {});
  EXPECT_TRUE(out.blocked_by_wall);
  EXPECT_LT(plant.pose().y_m, 3.91);
  plant.rotate(15.0 * std::numbers::pi / 180.0);
  EXPECT_NEAR(plant.pose().yaw_rad, std::numbers::pi / 2 + 15.0 * std::numbers::pi / 180.0, 1e-12);
}

}  // namespace
}  // namespace ahead::sim
