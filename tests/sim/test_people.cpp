// Crowd motion: goals reached, walls and the robot respected, speeds as configured.
#include <gtest/gtest.h>

#include <cmath>

#include "sim_hal/people.hpp"
#include "tests/sim/sim_test_worlds.hpp"

namespace ahead::sim {
namespace {

PersonSpec scripted(Point2 from, Point2 to, double speed = 1.2) {
  PersonSpec p;
  p.behavior = PersonBehavior::kScripted;
  p.start_m = from;
  p.waypoints = {to};
  p.preferred_speed_mps = speed;
  return p;
}

TEST(Crowd, ScriptedWalkerReachesItsGoalAtAboutItsSpeed) {
  const auto map = testing::room(12, 4);
  Crowd crowd;
  crowd.configure({}, *map, nullptr, {}, {scripted(Point2{1, 2}, Point2{11, 2})}, 1);
  const Point2 far_robot{100, 100};
  double t = 0;
  int steps_to_arrive = -1;
  for (int i = 0; i < 400; ++i, t += 0.05) {
    crowd.step(0.05, t, far_robot, 0.1);
    if (steps_to_arrive < 0 && norm(crowd.people()[0].position_m - Point2{11, 2}) < 0.35) steps_to_arrive = i;
  }
  ASSERT_GT(steps_to_arrive, 0);
  const double time_s = steps_to_arrive * 0.05;
  EXPECT_GT(time_s, 10.0 / 1.2);                         // cannot beat the preferred speed much
  EXPECT_LT(time_s, 10.0 / 1.2 + 2.5);                   // acceleration and slowing at the end
  EXPECT_LT(norm(crowd.people()[0].velocity_mps), 0.1);  // stands at the end
}

TEST(Crowd, PeopleNeverEnterWallsAndNeverWalkThroughTheRobot) {
  const auto map = testing::room(8, 1.0);  // a 1 m corridor
  Crowd crowd;
  crowd.configure({}, *map, nullptr, {}, {scripted(Point2{7, 0.5}, Point2{0.5, 0.5})}, 2);
  const Point2 robot{4.0, 0.5};  // blocks the corridor
  double t = 0;
  bool blocked = false;
  for (int i = 0; i < 300; ++i, t += 0.05) {
    crowd.step(0.05, t, robot, 0.1);
    const PersonState& p = crowd.people()[0];
    EXPECT_GE(map->clearance_m(p.position_m), p.radius_m - 0.02) << "t=" << t;
    EXPECT_GE(norm(p.position_m - robot), p.radius_m + 0.1 - 1e-9) << "t=" << t;
    blocked |= p.blocked_by_robot;
  }
  EXPECT_TRUE(blocked);
  EXPECT_GT(crowd.people()[0].position_m.x_m, 4.0);  // cannot pass in a 1 m corridor
}

TEST(Crowd, PersonBumpingIntoTheRobotInTheOpenStepsAroundIt) {
  const auto map = testing::room(10, 10);
  Crowd crowd;
  crowd.configure({}, *map, nullptr, {}, {scripted(Point2{1, 5}, Point2{9, 5})}, 3);
  const Point2 robot{5.0, 5.0};  // exactly on the line, the robot unseen
  double t = 0;
  for (int i = 0; i < 400; ++i, t += 0.05) crowd.step(0.05, t, robot, 0.1);
  EXPECT_LT(norm(crowd.people()[0].position_m - Point2{9, 5}), 0.5);
}

TEST(Crowd, SpeedsDrawnFromTheConfiguredDistribution) {
  const auto map = testing::room(40, 40);
  std::vector<PersonSpec> specs;
  for (int i = 0; i < 200; ++i)
    specs.push_back(scripted(Point2{1 + (i % 20) * 1.9, 1 + (i / 20) * 1.9}, Point2{39, 39}, -1));
  CrowdParams params;
  Crowd crowd;
  crowd.configure(params, *map, nullptr, {}, specs, 11);
  double t = 0;
  for (int i = 0; i < 60; ++i, t += 0.05) crowd.step(0.05, t, Point2{-100, -100}, 0.1);
  double sum = 0;
  for (const PersonState& p : crowd.people()) {
    const double v = norm(p.velocity_mps);
    EXPECT_LE(v, 1.3 * params.speed_max_mps + 1e-9);
    sum += v;
  }
  const double mean = sum / 200;
  EXPECT_GT(mean, 0.95);  // about N(1.2, 0.2), slowed a little by crowding
  EXPECT_LT(mean, 1.45);
}

TEST(Crowd, WalkersOnAGraphKeepWalking) {
  const auto map = testing::room(10, 10);
  WalkGraph graph;
  graph.nodes = {Point2{1, 1}, Point2{9, 1}, Point2{9, 9}, Point2{1, 9}};
  // A 4-cycle: next hop toward a node two steps away goes clockwise.
  const uint16_t hops[4][4] = {{0, 1, 1, 3}, {0, 1, 2, 2}, {3, 1, 2, 3}, {0, 0, 2, 3}};
  for (auto& row : hops)
    for (uint16_t h : row) graph.next_hop.push_back(h);
  PersonSpec walker;
  walker.behavior = PersonBehavior::kWalker;
  walker.start_m = Point2{1, 1};
  Crowd crowd;
  crowd.configure({}, *map, &graph, {}, {walker}, 5);
  double t = 0, travelled = 0;
  Point2 prev = crowd.people()[0].position_m;
  for (int i = 0; i < 1200; ++i, t += 0.05) {
    crowd.step(0.05, t, Point2{-100, -100}, 0.1);
    travelled += norm(crowd.people()[0].position_m - prev);
    prev = crowd.people()[0].position_m;
  }
  EXPECT_GT(travelled, 30.0);  // 60 s of walking between nodes, never stuck
}

TEST(Crowd, StandingPeopleSwayButStayPut) {
  const auto map = testing::room(6, 6);
  PersonSpec p;
  p.behavior = PersonBehavior::kStanding;
  p.start_m = Point2{3, 3};
  Crowd crowd;
  crowd.configure({}, *map, nullptr, {}, {p}, 9);
  double t = 0, max_offset = 0;
  for (int i = 0; i < 600; ++i, t += 0.05) {
    crowd.step(0.05, t, Point2{-100, -100}, 0.1);
    max_offset = std::max(max_offset, norm(crowd.people()[0].position_m - Point2{3, 3}));
  }
  EXPECT_GT(max_offset, 0.02);
  EXPECT_LT(max_offset, 0.3);
}

}  // namespace
}  // namespace ahead::sim
