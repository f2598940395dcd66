// Scenario files: a situation described as data (YAML; docs/scenarios.md): free space
// as rectangles and polygons, doors, obstacles (walls, or furniture boxes with a
// height), the robot's start, the goal and an optional route, the instruction, the time
// limit, a seed, and people with behaviours (scripted, standing, random_walk, group,
// flow). Loading checks everything before any episode runs: unknown keys, values out
// of range, people or goals outside free space, a start in an obstacle, a route the
// robot cannot follow, people overlapping at the start, more people than kMaxPeople.
// Every error names the file, the line and the field. Set-up time (allocates).
#pragma once

#include <string>
#include <vector>

#include "hal/types.hpp"
#include "sim_hal/episode.hpp"

namespace ahead::sim {

struct Door {
  Point2 center_m;
  double width_m = 0.9;  // across the passage
  double depth_m = 0.2;  // along it (the wall's thickness)
  bool along_x = true;   // one walks through it along x (else along y)
  Point2 min_m() const;  // the free rectangle it opens
  Point2 max_m() const;
};

struct Scenario {
  std::string name;  // the file's `name`, else its stem
  std::string summary;
  Episode episode;
  std::vector<Door> doors;  // drawn by `ahead scenario --render`
};

// What the checks assume of the run: the robot's radius (the start, the goal and the
// route must leave it room) and the radius of a person whose file sets none.
struct ScenarioCheck {
  double robot_radius_m = hal::BaseLimits{}.radius_m;
  double person_radius_m = CrowdParams{}.radius_m;
};

// Parses and checks YAML text; `source` names it in errors ("FILE:LINE: FIELD: why"),
// `id_prefix` starts the episode id ("builtin:" or "scenario:"). false with the error.
[[nodiscard]] bool load_scenario_text(const std::string& text, const std::string& source, const std::string& id_prefix,
                                      Scenario& out, std::string& error, const ScenarioCheck& check = {});
[[nodiscard]] bool load_scenario_file(const std::string& path, Scenario& out, std::string& error,
                                      const ScenarioCheck& check = {});
// A file, or every *.yaml / *.yml of a folder, sorted by name. false when there are none.
[[nodiscard]] bool list_scenario_files(const std::string& path, std::vector<std::string>& files, std::string& error);

}  // namespace ahead::sim
