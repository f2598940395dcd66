// The built-in scenario suite: worlds that need no data folder (the embedded default of
// every command). Each has a start pose, a goal, a route of sub-goals and an
// instruction; people are scripted (deterministic paths) or random walkers (seeded).
#pragma once

#include <string>
#include <vector>

#include "sim_hal/episode.hpp"

namespace ahead::sim {

struct ScenarioInfo {
  std::string name;
  std::string summary;
};

const std::vector<ScenarioInfo>& builtin_scenarios();
// false (and error set) for an unknown name.
[[nodiscard]] bool make_builtin_scenario(const std::string& name, Episode& out, std::string& error);

}  // namespace ahead::sim
