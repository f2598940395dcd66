// Crowd motion: goals reached, walls and the robot respected, speeds as configured.
#include <gtest/gtest.h>

#include <cmath>

#include "sim_hal/people.hpp"
#include "tests/sim/sim_test_worlds.hpp"

namespace ahead::sim {
namespace {

PersonSpec scripted(Vec2 from, Vec2 to, double speed = 1.2) {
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
  crowd.configure({}, *map, nullptr, {}, {scripted(Vec2(1, 2), Vec2(11, 2))}, 1);
  const Vec2 far_robot(100, 100);
  double t = 0;
  int steps_to_arrive = -1;
  for (int i = 0; i < 400; ++i, t += 0.05) {
    crowd.step(0.05, t, far_robot, 0.1);
    if (steps_to_arrive < 0 && (crowd.people()[0].position_m - Vec2(11, 2)).norm() < 0.35) steps_to_arrive = i;
  }
  ASSERT_GT(steps_to_arrive, 0);
  const double time_s = steps_to_arrive * 0.05;
  EXPECT_GT(time_s, 10.0 / 1.2);        // cannot beat the preferred speed much
  EXPECT_LT(time_s, 10.0 / 1.2 + 2.5);  // acceleration and slowing at the end
  EXPECT_LT(crowd.people()[0].velocity_mps.norm(), 0.1);  // stands at the end
}

TEST(Crowd, PeopleNeverEnterWallsAndNeverWalkThroughTheRobot) {
  const auto map = testing::room(8, 1.0);  // a 1 m corridor
  Crowd crowd;
  crowd.configure({}, *map, nullptr, {}, {scripted(Vec2(7, 0.5), Vec2(0.5, 0.5))}, 2);
  const Vec2 robot(4.0, 0.5);  // blocks the corridor
  double t = 0;
  bool blocked = false;
  for (int i = 0; i < 300; ++i, t += 0.05) {
    crowd.step(0.05, t, robot, 0.1);
    const PersonState& p = crowd.people()[0];
    EXPECT_GE(map->clearance_m(p.position_m), p.radius_m - 0.02) << "t=" << t;
    EXPECT_GE((p.position_m - robot).norm(), p.radius_m + 0.1 - 1e-9) << "t=" << t;
    blocked |= p.blocked_by_robot;
  }
  EXPECT_TRUE(blocked);
  EXPECT_GT(crowd.people()[0].position_m.x(), 4.0);  // cannot pass in a 1 m corridor
}

TEST(Crowd, PersonBumpingIntoTheRobotInTheOpenStepsAroundIt) {
  const auto map = testing::room(10, 10);
  Crowd crowd;
  crowd.configure({}, *map, nullptr, {}, {scripted(Vec2(1, 5), Vec2(9, 5))}, 3);
  const Vec2 robot(5.0, 5.0);  // exactly on the line, the robot unseen
  double t = 0;
  for (int i = 0; i < 400; ++i, t += 0.05) crowd.step(0.05, t, robot, 0.1);
  EXPECT_LT((crowd.people()[0].position_m - Vec2(9, 5)).norm(), 0.5);
}

TEST(Crowd, SpeedsDrawnFromTheConfiguredDistribution) {
  const auto map = testing::room(40, 40);
  std::vector<PersonSpec> specs;
  for (int i = 0; i < 200; ++i) specs.push_back(scripted(Vec2(1 + (i % 20) * 1.9, 1 + (i / 20) * 1.9), Vec2(39, 39), -1));
  CrowdParams params;
  Crowd crowd;
  crowd.configure(params, *map, nullptr, {}, specs, 11);
  double t = 0;
  for (int i = 0; i < 60; ++i, t += 0.05) crowd.step(0.05, t, Vec2(-100, -100), 0.1);
  double sum = 0;
  for (const PersonState& p : crowd.people()) {
    const double v = p.velocity_mps.norm();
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
  graph.nodes = {Vec2(1, 1), Vec2(9, 1), Vec2(9, 9), Vec2(1, 9)};
  // A 4-cycle: next hop toward a node two steps away goes clockwise.
  const uint16_t hops[4][4] = {{0, 1, 1, 3}, {0, 1, 2, 2}, {3, 1, 2, 3}, {0, 0, 2, 3}};
  for (auto& row : hops)
    for (uint16_t h : row) graph.next_hop.push_back(h);
  PersonSpec walker;
  walker.behavior = PersonBehavior::kWalker;
  walker.start_m = Vec2(1, 1);
  Crowd crowd;
  crowd.configure({}, *map, &graph, {}, {walker}, 5);
  double t = 0, travelled = 0;
  Vec2 prev = crowd.people()[0].position_m;
  for (int i = 0; i < 1200; ++i, t += 0.05) {
    crowd.step(0.05, t, Vec2(-100, -100), 0.1);
    travelled += (crowd.people()[0].position_m - prev).norm();
    prev = crowd.people()[0].position_m;
  }
  EXPECT_GT(travelled, 30.0);  // 60 s of walking between nodes, never stuck
}

TEST(Crowd, StandingPeopleSwayButStayPut) {
  const auto map = testing::room(6, 6);
  PersonSpec p;
  p.behavior = PersonBehavior::kStanding;
  p.start_m = Vec2(3, 3);
  Crowd crowd;
  crowd.configure({}, *map, nullptr, {}, {p}, 9);
  double t = 0, max_offset = 0;
  for (int i = 0; i < 600; ++i, t += 0.05) {
    crowd.step(0.05, t, Vec2(-100, -100), 0.1);
    max_offset = std::max(max_offset, (crowd.people()[0].position_m - Vec2(3, 3)).norm());
  }
  EXPECT_GT(max_offset, 0.02);
  EXPECT_LT(max_offset, 0.3);
}

}  // namespace
}  // namespace ahead::sim
