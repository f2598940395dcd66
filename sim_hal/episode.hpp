// Episode: everything the simulator needs to run one navigation episode: the world, the
// people, the start pose, the goal, the route and the instruction. Built from scenario
// files (sim_hal/scenario_file.hpp) or by the Matterport3D/HA-R2R loaders (set-up time,
// allocates).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "hal/types.hpp"
#include "sim_hal/people.hpp"
#include "sim_hal/world_map.hpp"

namespace ahead::sim {

// `count` random walkers placed at free points of `region` (seeded), walking to random
// points of it; `person` gives their speed, radius, whether they see the robot, label.
struct WalkerGroup {
  int count = 0;
  int region = -1;  // index into Episode::regions
  PersonSpec person;
};

struct Episode {
  std::string id;    // "builtin:corridor_oncoming", "ha-r2r-de:5593_0", ...
  std::string scan;  // Matterport3D scan id, or the scenario name
  std::string instruction;
  hal::Pose2D start;
  Point2 goal_m;
  std::vector<Point2> route;  // ordered sub-goals; the last one is the goal
  double shortest_path_m = 0.0;
  std::shared_ptr<const WorldMap> map;
  std::shared_ptr<const WalkGraph> graph;  // may be null (builtin scenarios)
  std::vector<Region> regions;             // goal regions for walkers
  std::vector<PersonSpec> people;          // annotated or scripted people
  // Background crowd added by the simulator: count (>= 0) or, when count < 0,
  // density per m^2 of free space. Walkers take goals from crowd_region (or the graph).
  int crowd_count = 0;
  double crowd_density_per_m2 = 0.0;
  int crowd_region = -1;
  // Scenario files: random walkers placed before the background crowd, and flows.
  std::vector<WalkerGroup> walker_groups;
  std::vector<FlowSpec> flows;
  double time_limit_s = 0.0;  // > 0: replaces SimConfig::episode_limit_s
  uint64_t seed = 0;          // != 0: mixed into the run's seed for the random parts
};

}  // namespace ahead::sim
