// The built-in scenario suite is complete and well-formed, and the corridor scenario
// shows the paper's Figure 1 deadlock for an agent without human awareness.
#include <gtest/gtest.h>

#include <set>

#include "firmware_like/sim_episode.hpp"
#include "sim_hal/scenarios.hpp"

namespace ahead::sim {
namespace {

TEST(Scenarios, SuiteHasTheRequiredWorldsAndEachIsWellFormed) {
  std::set<std::string> names;
  for (const auto& info : builtin_scenarios()) names.insert(info.name);
  for (const char* required : {"corridor_oncoming", "doorway", "crossing_flow", "overtaking", "standing_group",
                               "circle_crossing", "dense_lobby", "empty_corridor"}) {
    EXPECT_TRUE(names.count(required)) << required;
  }
  for (const auto& info : builtin_scenarios()) {
    Episode e;
    std::string error;
    ASSERT_TRUE(make_builtin_scenario(info.name, e, error)) << error;
    EXPECT_FALSE(e.instruction.empty()) << info.name;
    ASSERT_FALSE(e.route.empty()) << info.name;
    EXPECT_EQ(e.route.back(), e.goal_m);
    EXPECT_GT(e.map->clearance_m(Point2{e.start.x_m, e.start.y_m}), 0.1) << info.name << " start";
    for (const Point2& w : e.route) EXPECT_GT(e.map->clearance_m(w), 0.1) << info.name << " route";
    for (const PersonSpec& p : e.people) EXPECT_GT(e.map->clearance_m(p.start_m), 0.25) << info.name << " person";
    EXPECT_GT(e.shortest_path_m, 3.0) << info.name;
  }
  Episode e;
  std::string error;
  EXPECT_FALSE(make_builtin_scenario("nope", e, error));
  EXPECT_NE(error.find("corridor_oncoming"), std::string::npos);  // lists the known ones
}

TEST(Scenarios, CirclingCrowdAndDenseLobbyHaveTheirPeople) {
  Episode e;
  std::string error;
  ASSERT_TRUE(make_builtin_scenario("circle_crossing", e, error));
  EXPECT_EQ(e.people.size(), 5u);
  for (const PersonSpec& p : e.people) EXPECT_NEAR(norm(p.start_m), 4.0, 1e-9);
  ASSERT_TRUE(make_builtin_scenario("dense_lobby", e, error));
  SimWorld world;
  ASSERT_TRUE(world.configure({}, e, 1));
  EXPECT_EQ(world.people().size(), 30u);  // 0.3 per m^2 on 100 m^2
}

firmware::EpisodeOutcome run(const std::string& name) {
  Episode e;
  std::string error;
  EXPECT_TRUE(make_builtin_scenario(name, e, error));
  firmware::SimEpisode episode;
  EXPECT_TRUE(episode.setup(e, {}));
  return episode.run();
}

TEST(Scenarios, RouteFollowerDeadlocksInTheOncomingCorridorButNotWhenItIsEmpty) {
  const auto oncoming = run("corridor_oncoming");
  EXPECT_FALSE(oncoming.metrics.success);
  EXPECT_GT(oncoming.metrics.collisions_human, 10);
  const auto empty = run("empty_corridor");
  EXPECT_TRUE(empty.metrics.success);
  EXPECT_EQ(empty.metrics.collisions, 0);
}

}  // namespace
}  // namespace ahead::sim
