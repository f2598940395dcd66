// Scenario files: the built-in suite as files is the C++ suite it replaced, bit for bit
// (episodes, worlds, people's motion, results, pictures); each behaviour moves as its
// parameters say; every bad file is refused with its file, line and field.
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/core.hpp>

#include "firmware_like/sim_episode.hpp"
#include "sim_hal/renderer.hpp"
#include "sim_hal/scenario_file.hpp"
#include "sim_hal/scenarios.hpp"
#include "sim_hal/sim_world.hpp"
#include "sim_hal/topdown.hpp"
#include "tests/sim/reference_scenarios.hpp"
#include "tests/sim/world_digest.hpp"

namespace ahead::sim {
namespace {

bool same_image(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != b.type()) return false;
  cv::Mat diff;
  cv::absdiff(a, b, diff);
  return cv::countNonZero(diff.reshape(1)) == 0;
}

void expect_same_people(const std::vector<PersonSpec>& a, const std::vector<PersonSpec>& b, const std::string& name) {
  ASSERT_EQ(a.size(), b.size()) << name;
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].behavior, b[i].behavior) << name << " person " << i;
    EXPECT_EQ(a[i].start_m, b[i].start_m) << name << " person " << i;
    EXPECT_EQ(a[i].waypoints, b[i].waypoints) << name << " person " << i;
    EXPECT_EQ(a[i].start_time_s, b[i].start_time_s) << name << " person " << i;
    EXPECT_EQ(a[i].preferred_speed_mps, b[i].preferred_speed_mps) << name << " person " << i;
    EXPECT_EQ(a[i].loop, b[i].loop) << name << " person " << i;
    EXPECT_EQ(a[i].label, b[i].label) << name << " person " << i;
    EXPECT_EQ(a[i].speed_factor, b[i].speed_factor) << name << " person " << i;
    EXPECT_EQ(a[i].radius_m, b[i].radius_m) << name << " person " << i;
    EXPECT_EQ(a[i].sway_m, b[i].sway_m) << name << " person " << i;
    EXPECT_EQ(a[i].see_robot, b[i].see_robot) << name << " person " << i;
    EXPECT_EQ(a[i].group, b[i].group) << name << " person " << i;
  }
}

TEST(ScenarioFiles, BuiltinFilesAreTheCppSuiteTheyReplacedBitForBit) {
  ASSERT_EQ(builtin_scenarios().size(), 8u);
  for (const ScenarioInfo& info : builtin_scenarios()) {
    SCOPED_TRACE(info.name);
    Episode file, reference;
    std::string error;
    ASSERT_TRUE(make_builtin_scenario(info.name, file, error)) << error;
    ASSERT_TRUE(testing::make_reference_scenario(info.name, reference));
    EXPECT_FALSE(info.summary.empty());
    EXPECT_EQ(file.id, reference.id);
    EXPECT_EQ(file.instruction, reference.instruction);
    EXPECT_EQ(file.start.x_m, reference.start.x_m);
    EXPECT_EQ(file.start.y_m, reference.start.y_m);
    EXPECT_EQ(file.start.yaw_rad, reference.start.yaw_rad);
    EXPECT_EQ(file.goal_m, reference.goal_m);
    EXPECT_EQ(file.route, reference.route);
    EXPECT_EQ(file.shortest_path_m, reference.shortest_path_m);
    EXPECT_EQ(file.map->origin_m(), reference.map->origin_m());
    EXPECT_TRUE(same_image(file.map->free_mask(), reference.map->free_mask()));
    expect_same_people(file.people, reference.people, info.name);
    // The same world over time: everyone where the C++ scenario put them, every step.
    SimWorld a, b;
    ASSERT_TRUE(a.configure({}, file, 11));
    ASSERT_TRUE(b.configure({}, reference, 11));
    for (int step = 0; step < 400; ++step) {
      ASSERT_EQ(a.people().size(), b.people().size());
      for (size_t i = 0; i < a.people().size(); ++i) {
        ASSERT_EQ(a.people()[i].position_m, b.people()[i].position_m) << "step " << step << " person " << i;
      }
      a.step();
      b.step();
    }
  }
}

// Recorded at 8f01b35, the last commit before scenario files (the C++ suite and the
// simulator before flows, groups, per-person radii and low boxes): the files' worlds
// unfold exactly as the C++ ones did then.
TEST(ScenarioFiles, BuiltinWorldsUnfoldAsBeforeScenarioFilesBitForBit) {
  const std::pair<const char*, uint64_t> recorded[] = {
      {"corridor_oncoming", 0x6bed6cb6cef81a5full}, {"doorway", 0xfa286681b174920aull},
      {"crossing_flow", 0x75536e24ee2c8319ull},     {"overtaking", 0x2a2228848d3b9237ull},
      {"standing_group", 0x60b1119b1c45223eull},    {"circle_crossing", 0xeabab4a49b006174ull},
      {"dense_lobby", 0x476eeb27bdb554fdull},       {"empty_corridor", 0xbf92c939b6529e1aull}};
  for (const auto& [name, digest] : recorded) {
    Episode e;
    std::string error;
    ASSERT_TRUE(make_builtin_scenario(name, e, error)) << error;
    EXPECT_EQ(testing::world_digest(e, 600), digest) << name;
  }
}

TEST(ScenarioFiles, BuiltinFileRunsGiveTheCppSuitesResultsAndPictures) {
  for (const char* name : {"corridor_oncoming", "dense_lobby"}) {
    SCOPED_TRACE(name);
    Episode file, reference;
    std::string error;
    ASSERT_TRUE(make_builtin_scenario(name, file, error)) << error;
    ASSERT_TRUE(testing::make_reference_scenario(name, reference));
    firmware::EpisodeOptions options;
    options.agent = "ahead";
    options.seed = 5;
    firmware::SimEpisode run_file, run_reference;
    ASSERT_TRUE(run_file.setup(file, options));
    ASSERT_TRUE(run_reference.setup(reference, options));
    const auto a = run_file.run(), b = run_reference.run();
    EXPECT_EQ(a.ticks, b.ticks);
    EXPECT_EQ(a.metrics.success, b.metrics.success);
    EXPECT_EQ(a.metrics.collisions, b.metrics.collisions);
    EXPECT_EQ(a.metrics.time_s, b.metrics.time_s);
    EXPECT_EQ(a.metrics.path_length_m, b.metrics.path_length_m);
    EXPECT_EQ(a.metrics.NE_m, b.metrics.NE_m);
    EXPECT_EQ(run_file.world().robot_pose().x_m, run_reference.world().robot_pose().x_m);
  }
  // load -> render: the same picture as the C++ episode's, and again the same.
  Scenario scenario;
  std::string error;
  ASSERT_TRUE(
      load_scenario_text(builtin_scenario_text("circle_crossing"), "circle_crossing.yaml", "builtin:", scenario, error))
      << error;
  Scenario reference = scenario;
  ASSERT_TRUE(testing::make_reference_scenario("circle_crossing", reference.episode));
  const cv::Mat picture = draw_scenario(scenario);
  EXPECT_TRUE(same_image(picture, draw_scenario(reference)));
  EXPECT_TRUE(same_image(picture, draw_scenario(scenario)));
  EXPECT_GT(cv::countNonZero(picture.reshape(1)), 0);
}

// A minimal valid file; tests add or replace lines.
const std::string kRoom = R"(instruction: Cross the room.
free:
  - rect: [0, 0, 12, 6]
robot: {start: [1, 1]}
goal: [11, 5]
)";

Scenario load_ok(const std::string& text) {
  Scenario s;
  std::string error;
  EXPECT_TRUE(load_scenario_text(text, "test.yaml", "scenario:", s, error)) << error;
  return s;
}

std::string load_error(const std::string& text) {
  Scenario s;
  std::string error;
  EXPECT_FALSE(load_scenario_text(text, "bad.yaml", "scenario:", s, error)) << text;
  return error;
}

// The error names the file, the line and the field.
void expect_error(const std::string& text, int line, const std::string& field, const std::string& why) {
  const std::string error = load_error(text);
  EXPECT_NE(error.find("bad.yaml:" + std::to_string(line) + ": " + field + ":"), std::string::npos) << error;
  EXPECT_NE(error.find(why), std::string::npos) << error;
}

TEST(ScenarioFiles, BadFilesNameFileLineAndField) {
  expect_error(kRoom + "colour: red\n", 6, "colour", "unknown key");
  expect_error(kRoom + "people:\n  - {behavior: standing, at: [5, 3], sped_mps: 1}\n", 7, "people[0].sped_mps",
               "unknown key");
  expect_error(kRoom + "people:\n  - {behavior: dancing, at: [5, 3]}\n", 7, "people[0].behavior", "unknown behaviour");
  // People and goals outside the free space; a start inside an obstacle.
  expect_error(kRoom + "people:\n  - {behavior: standing, at: [14, 3]}\n", 7, "people[0]", "outside the free space");
  expect_error(kRoom + "people:\n  - behavior: scripted\n    waypoints: [[5, 3], [5, 9]]\n", 8, "people[0].waypoints",
               "outside the free space");
  expect_error(R"(instruction: x
free: [{rect: [0, 0, 12, 6]}]
robot: {start: [1, 1]}
goal: [13, 5]
)",
               4, "goal", "outside the free space");
  expect_error(kRoom + "obstacles:\n  - {box: [0.5, 0.5, 1.5, 1.5], height_m: 0.8}\n", 4, "robot.start",
               "inside a wall or an obstacle");
  // A route that is not connected: a leg through a wall, or no way at all.
  const std::string two_rooms = R"(instruction: x
free:
  - rect: [0, 0, 4, 4]
  - rect: [5, 0, 9, 4]
robot: {start: [1, 1]}
goal: [8, 2]
)";
  expect_error(two_rooms + "route: [[3, 2]]\n", 6, "goal", "the route is not connected");
  expect_error(two_rooms, 6, "goal", "cannot be reached from the start");
  // Overlapping people at the start, more people than a world holds.
  expect_error(kRoom + "people:\n  - {behavior: standing, at: [5, 3]}\n  - {behavior: standing, at: [5.3, 3]}\n", 8,
               "people[1]", "overlaps people[0] at the start");
  expect_error(kRoom +
                   "people:\n  - {behavior: random_walk, region: [0, 0, 12, 6], count: 40}\n"
                   "  - {behavior: flow, from: [0, 0, 1, 6], to: [11, 0, 12, 6], rate_per_min: 10, max_active: 30}\n",
               7, "people", "more than the 64 a world holds");
  // Values: range, type, finiteness, malformed YAML, missing keys.
  expect_error(kRoom + "time_limit_s: 1e40\n", 6, "time_limit_s", "outside [1, 3600]");
  expect_error(kRoom + "people:\n  - {behavior: standing, at: [5, 3], radius_m: fast}\n", 7, "people[0].radius_m",
               "not a number");
  expect_error(kRoom + "people:\n  - {behavior: standing, at: [.nan, 3]}\n", 7, "people[0].at[0]", "finite");
  expect_error("instruction: [unclosed\n", 2, "malformed YAML", "");
  expect_error("free: [{rect: [0, 0, 4, 4]}]\nrobot: {start: [1, 1]}\ngoal: [3, 3]\n", 1, "instruction", "missing");
  expect_error(kRoom + "people:\n  - behavior: group\n    members: [[5, 3], [6, 3], [7, 3], [8, 3], [9, 3]]\n", 8,
               "people[0].members", "2 to 4 members");
  // Keys given twice, a map where a number belongs, keys that would be ignored.
  expect_error(kRoom + "seed: 1\nseed: 2\n", 7, "seed", "given twice");
  expect_error(kRoom + "time_limit_s: {value: 3}\n", 6, "time_limit_s", "expected a number");
  expect_error(kRoom + "people:\n  - {behavior: group, members: [[5, 3], [6, 3]], spacing_m: 1}\n", 7,
               "people[0].members", "either members or center");
  expect_error(kRoom + "people:\n  - {behavior: group, center: [5, 3], start_s: 2}\n", 7, "people[0].start_s",
               "only for a walking group");
  expect_error(kRoom + "people:\n  - {behavior: scripted, waypoints: [[5, 3], [8, 3]], speed_mps: 2.5}\n", 7,
               "people[0].speed_mps", "outside [0.05, 1.8]");
  expect_error(kRoom +
                   "people:\n  - {behavior: flow, from: [0, 0, 1, 6], to: [11, 0, 12, 6], rate_per_min: 10, "
                   "start_s: 20, end_s: 10}\n",
               7, "people[0].end_s", "before start_s");
  expect_error(kRoom + "people:\n  - {behavior: random_walk, region: [20, 20, 30, 30]}\n", 7, "people[0].region",
               "outside the free space");
  expect_error(R"(instruction: x
free: [{rect: [0, 0, 4, 6]}, {rect: [6, 0, 10, 6]}, {rect: [4, 2.8, 6, 3.2]}]
robot: {start: [1, 1]}
goal: [8, 3]
people:
  - {behavior: random_walk, region: [2, 0.5, 8, 5.5]}
)",
               6, "people[0].region", "its centre");
  std::string boxes = kRoom + "obstacles:\n";
  for (int i = 0; i < 65; ++i)
    boxes += "  - {box: [" + std::to_string(2 + i % 8) + ", " + std::to_string(0.1 + 0.08 * (i / 8)) + ", " +
             std::to_string(2.5 + i % 8) + ", " + std::to_string(0.15 + 0.08 * (i / 8)) + "], height_m: 0.5}\n";
  expect_error(boxes, 7, "obstacles", "at most 64");
  EXPECT_NE(load_error(kRoom + "---\n" + kRoom).find("bad.yaml:1: (file): expected one YAML document, found 2"),
            std::string::npos);
  EXPECT_NE(load_error(kRoom + "---\n---\n---\n---\n" + kRoom).find("found 5"), std::string::npos);
  EXPECT_NE(load_error(kRoom + "---\n").find("found 2"), std::string::npos);
  EXPECT_NE(load_error("# only a comment\n").find("found 0"), std::string::npos);
  // yaml-cpp 0.7's LoadAll() never returned on these (jbeder/yaml-cpp#1319; found by
  // fuzzing, fuzz/regressions/scenario_yaml/): an error now, at once, where it stuck.
  for (const std::string& stuck :
       {std::string(",\n"), std::string("# a comment\n, 5, 3]\n  - rect: [1, 2]\n"), kRoom + "---\n, anything\n"}) {
    const std::string why = load_error(stuck);
    EXPECT_NE(why.find("malformed YAML"), std::string::npos) << stuck << " -> " << why;
  }
}

TEST(ScenarioFiles, QueuedEntrantsMayOverlapButNotThoseAlreadyThere) {
  // A scripted person who has not started yet may wait on another's start point.
  load_ok(kRoom +
          "people:\n  - {behavior: standing, at: [5, 3]}\n"
          "  - {behavior: scripted, waypoints: [[5.2, 3], [8, 3]], start_s: 4}\n");
  load_error(kRoom +
             "people:\n  - {behavior: standing, at: [5, 3]}\n"
             "  - {behavior: scripted, waypoints: [[5.2, 3], [8, 3]]}\n");
}

double time_to_reach(SimWorld& world, size_t person, const Point2& target_m, double limit_s) {
  while (!world.done() && world.time_s() < limit_s) {
    for (const PersonState& p : world.people()) {
      if (p.id == person && norm(p.position_m - target_m) < 0.35) return world.time_s();
    }
    world.step();
  }
  return -1;
}

TEST(ScenarioBehaviours, ScriptedReachesItsWaypointsInOrderAtItsSpeed) {
  Scenario s = load_ok(kRoom +
                       "people:\n  - behavior: scripted\n    waypoints: [[2, 3], [10, 3], [10, 5]]\n"
                       "    speed_mps: 0.8\n    start_s: 2\n");
  SimWorld world;
  ASSERT_TRUE(world.configure({}, s.episode, 1));
  const double first_s = time_to_reach(world, 0, Point2{10, 3}, 60);
  ASSERT_GT(first_s, 0);
  EXPECT_GT(first_s, 2.0 + 8.0 / 0.8);        // waits until 2 s, then no faster than its speed
  EXPECT_LT(first_s, 2.0 + 8.0 / 0.8 + 2.5);  // acceleration and slowing at the waypoint
  const double second_s = time_to_reach(world, 0, Point2{10, 5}, 60);
  EXPECT_GT(second_s, first_s + 1.0);  // then the next one
}

TEST(ScenarioBehaviours, StandingSwaysAroundItsPlaceAndGroupsKeepTheirShape) {
  Scenario s = load_ok(kRoom +
                       "people:\n  - {behavior: standing, at: [3, 3], sway_m: 0.2}\n"
                       "  - {behavior: group, center: [6, 2], count: 3, spacing_m: 1.0, waypoints: [[10, 4]], "
                       "speed_mps: 0.7}\n");
  ASSERT_EQ(s.episode.people.size(), 4u);
  SimWorld world;
  ASSERT_TRUE(world.configure({}, s.episode, 1));
  double max_offset = 0, max_spread_error = 0;
  for (int step = 0; step < 200; ++step) {
    world.step();
    const auto people = world.people();
    max_offset = std::max(max_offset, norm(people[0].position_m - Point2{3, 3}));
    for (size_t a = 1; a < 4; ++a) {
      for (size_t b = a + 1; b < 4; ++b)
        max_spread_error =
            std::max(max_spread_error, std::abs(norm(people[a].position_m - people[b].position_m) - 1.0));
    }
  }
  EXPECT_GT(max_offset, 0.1);   // it sways ...
  EXPECT_LT(max_offset, 0.35);  // ... around its place
  EXPECT_LT(max_spread_error, 0.3);
  Point2 center{};
  for (size_t m = 1; m < 4; ++m) center += world.people()[m].position_m / 3.0;
  EXPECT_LT(norm(center - Point2{10, 4}), 0.5);  // the group arrived together
}

TEST(ScenarioBehaviours, RandomWalkersStayInTheirRegionAndMove) {
  Scenario s = load_ok(kRoom +
                       "people:\n  - {behavior: random_walk, region: [6, 0.5, 11.5, 5.5], count: 6, "
                       "radius_m: 0.3, sees_robot: true}\n");
  SimWorld world;
  ASSERT_TRUE(world.configure({}, s.episode, 3));
  ASSERT_EQ(world.people().size(), 6u);
  double travelled = 0;
  for (int step = 0; step < 400; ++step) {
    world.step();
    for (const PersonState& p : world.people()) {
      EXPECT_EQ(p.radius_m, 0.3);
      EXPECT_GT(p.position_m.x_m, 5.5);
      travelled += norm(p.velocity_mps) * 0.05;
    }
  }
  EXPECT_GT(travelled / 6 / 20.0, 0.3);  // mean speed over the 20 s
}

TEST(ScenarioBehaviours, FlowArrivesAtItsRateAndLeavesAtTheExit) {
  Scenario s = load_ok(R"(instruction: x
free: [{rect: [0, 0, 30, 4]}]
robot: {start: [1, 0.5]}
goal: [2, 0.5]
time_limit_s: 300
people:
  - {behavior: flow, from: [1, 2, 3, 4], to: [27, 0, 29, 4], rate_per_min: 30, max_active: 20, speed_mps: 1.2}
)");
  SimWorld world;
  ASSERT_TRUE(world.configure({}, s.episode, 4));
  EXPECT_EQ(world.people().size(), 0u);  // nobody until the first arrival
  size_t most_present = 0;
  while (world.time_s() < 200.0) {
    world.step();
    most_present = std::max(most_present, world.people().size());
    for (const PersonState& p : world.people()) EXPECT_GE(p.position_m.x_m, 0.5);
  }
  const FlowCounts counts = world.crowd().flow_counts();
  const double expected = 200.0 * 30 / 60;  // 100
  EXPECT_GT(counts.arrived, 0.9 * expected);
  EXPECT_LT(counts.arrived, 1.1 * expected);
  EXPECT_GT(counts.left, counts.arrived - 25);  // about 22 s to walk 26 m: the rest are on the way
  EXPECT_LE(most_present, 20u);
  EXPECT_EQ(counts.delayed, 0u);
}

TEST(ScenarioFiles, TimeLimitSeedPolygonsAndAPlannedRoute) {
  // An L-shaped hall as a polygon; no route given: one is planned around the corner.
  Scenario s = load_ok(R"(instruction: x
free:
  - polygon: [[0, 0], [10, 0], [10, 2], [2, 2], [2, 10], [0, 10]]
robot: {start: [1, 9]}
goal: [9, 1]
time_limit_s: 30
seed: 7
people:
  - {behavior: random_walk, region: [0, 0, 10, 2], count: 3}
)");
  EXPECT_FALSE(s.episode.map->is_free(Point2{5, 5}));
  EXPECT_TRUE(s.episode.map->is_free(Point2{1, 5}));
  ASSERT_GE(s.episode.route.size(), 2u);
  EXPECT_GT(s.episode.shortest_path_m, 13.5);  // around the corner, not the 11.3 m diagonal
  Point2 from{s.episode.start.x_m, s.episode.start.y_m};
  for (const Point2& w : s.episode.route) {
    for (int k = 0; k <= 20; ++k) EXPECT_GT(s.episode.map->clearance_m(from + (w - from) * (k / 20.0)), 0.1);
    from = w;
  }
  SimWorld world;
  ASSERT_TRUE(world.configure({}, s.episode, 1));
  while (!world.done()) world.step();
  EXPECT_NEAR(world.time_s(), 30.0, 0.051);
  // The file's seed changes the random parts; the same seed gives the same world.
  Scenario other = s;
  other.episode.seed = 8;
  SimWorld a, b, c;
  ASSERT_TRUE(a.configure({}, s.episode, 1));
  ASSERT_TRUE(b.configure({}, s.episode, 1));
  ASSERT_TRUE(c.configure({}, other.episode, 1));
  EXPECT_EQ(a.people()[0].position_m, b.people()[0].position_m);
  EXPECT_NE(a.people()[0].position_m, c.people()[0].position_m);
}

TEST(ScenarioFiles, FurnitureIsSeenOverAndPeopleBehindItAbove) {
  // A 0.7 m table between the robot and the far wall: low rows see the table, high rows
  // the wall behind it, and the robot cannot pass through it.
  Scenario s = load_ok(R"(instruction: x
free: [{rect: [0, -3, 10, 3]}]
obstacles:
  - {box: [3, -0.5, 4, 0.5], height_m: 0.7}
robot: {start: [1, 0], yaw_rad: 0}
goal: [9, 2]
)");
  const WorldMap& map = *s.episode.map;
  ASSERT_EQ(map.low_boxes().size(), 1u);
  EXPECT_FALSE(map.is_free(Point2{3.5, 0}));
  EXPECT_NEAR(map.raycast(Point2{1, 0}, Point2{1, 0}, 20).distance_m, 9.0, 0.06);  // rays pass over it
  hal::CameraSpec camera;
  camera.views = 1;
  PanoramaRenderer renderer;
  renderer.configure(camera);
  hal::PanoramaFrame frame;
  frame.allocate(camera);
  rt::Rng rng(1);
  renderer.render(map, {}, s.episode.start, frame, rng);
  const int c = camera.width_px / 2;
  int table = 0, wall_above = 0;
  for (int r = 0; r < camera.height_px; ++r) {
    const cv::Vec3b color = frame.rgb[0].at<cv::Vec3b>(r, c);
    const float depth = frame.depth_m[0].at<float>(r, c);
    if (color == kFurnitureColor) {
      ++table;
      EXPECT_NEAR(depth, 2.0, 0.05);  // the table's front face, 2 m ahead
    } else if (color == kFurnitureTopColor) {
      ++table;
      EXPECT_GE(depth, 2.0 - 0.05);
      EXPECT_LE(depth, 3.0 + 0.05);
    } else if (depth > 8.5f) {
      ++wall_above;
    }
  }
  EXPECT_GT(table, 0);
  EXPECT_GT(wall_above, 0);
}

TEST(ScenarioFiles, ABoxAgainstAWallLeavesTheWallWhole) {
  // Two rooms with a 0.2 m wall between them; a low box across the wall.
  Scenario s = load_ok(R"(instruction: x
free: [{rect: [0, 0, 5, 4]}, {rect: [5.2, 0, 10, 4]}]
doors: [{center: [5.1, 3.5], width_m: 0.8}]
obstacles:
  - {box: [4.6, 1.5, 5.6, 2.5], height_m: 0.6}
robot: {start: [1, 2], yaw_rad: 0}
goal: [9, 2]
)");
  const WorldMap& map = *s.episode.map;
  const RayHit hit = map.raycast(Point2{1, 2}, Point2{1, 0}, 20);
  ASSERT_TRUE(hit.hit);
  EXPECT_NEAR(hit.distance_m, 4.0, 0.06);     // the wall at x = 5, not the far room's wall at 10
  EXPECT_FALSE(map.is_free(Point2{4.8, 2}));  // the box's part in the first room blocks motion
  // A full-height box over part of a low one is solid, whichever comes first in the file.
  for (const char* order : {"[{box: [2, 0.5, 3, 1.5], height_m: 0.6}, {box: [2.5, 0.5, 3.5, 1.5]}]",
                            "[{box: [2.5, 0.5, 3.5, 1.5]}, {box: [2, 0.5, 3, 1.5], height_m: 0.6}]"}) {
    Scenario boxes = load_ok(std::string("instruction: x\nfree: [{rect: [0, 0, 10, 4]}]\nobstacles: ") + order +
                             "\nrobot: {start: [1, 3], yaw_rad: 0}\ngoal: [9, 3]\n");
    const RayHit through = boxes.episode.map->raycast(Point2{1, 1}, Point2{1, 0}, 20);
    ASSERT_TRUE(through.hit) << order;
    EXPECT_NEAR(through.distance_m, 1.5, 0.06) << order;  // the tall box's face at x = 2.5, not the wall at 10
  }
}

TEST(ScenarioFiles, FlowTrailsHaveOneSamplePerSlotWithBreaksWhileEmpty) {
  Scenario s = load_ok(R"(instruction: x
free: [{rect: [0, 0, 12, 4]}]
robot: {start: [1, 0.5]}
goal: [2, 0.5]
time_limit_s: 40
people:
  - {behavior: standing, at: [6, 3.5]}
  - {behavior: flow, from: [1, 2, 2, 3.5], to: [10, 1, 11.5, 3.5], rate_per_min: 20, max_active: 3, speed_mps: 1.5}
)");
  SimWorld world;
  ASSERT_TRUE(world.configure({}, s.episode, 2));
  while (!world.done()) world.step();
  const auto& trails = world.trace().people;
  ASSERT_EQ(trails.size(), 4u);  // the standing person and three slots
  bool slot_was_empty = false, slot_was_used = false;
  for (const auto& trail : trails) {
    EXPECT_EQ(trail.size(), trails[0].size());  // sample k is the same time for everyone
    for (const Point2& p : trail) (std::isnan(p.x_m) ? slot_was_empty : slot_was_used) = true;
  }
  EXPECT_TRUE(slot_was_empty);
  EXPECT_TRUE(slot_was_used);
  EXPECT_GT(world.crowd().flow_counts().left, 5u);
}

}  // namespace
}  // namespace ahead::sim
