// The built-in scenario suite: worlds that need no data folder (the embedded default of
// every command). They are scenario files (scenarios/builtin/*.yaml), compiled into the
// binaries and loaded by the same code as a user's file (sim_hal/scenario_file.hpp).
#pragma once

#include <string>
#include <vector>

#include "sim_hal/episode.hpp"

namespace ahead::sim {

struct ScenarioInfo {
  std::string name;
  std::string summary;
};

// In the suite's order (an episode's index in it seeds its crowd).
const std::vector<ScenarioInfo>& builtin_scenarios();
// false (and error set) for an unknown name.
[[nodiscard]] bool make_builtin_scenario(const std::string& name, Episode& out, std::string& error);
// The file's text, or nullptr for an unknown name.
const char* builtin_scenario_text(const std::string& name);

}  // namespace ahead::sim
