#include "sim_hal/scenarios.hpp"

#include <cstdio>
#include <cstdlib>

#include "sim_hal/scenario_file.hpp"

namespace ahead::sim {
namespace {

struct Embedded {
  const char* name;
  const char* text;
};

constexpr Embedded kBuiltin[] =
#include "builtin_scenarios.inc"
    ;

// Errors name the repository file the text was compiled from.
std::string source_of(const std::string& name) { return "scenarios/builtin/" + name + ".yaml"; }

}  // namespace

const char* builtin_scenario_text(const std::string& name) {
  for (const Embedded& e : kBuiltin) {
    if (name == e.name) return e.text;
  }
  return nullptr;
}

const std::vector<ScenarioInfo>& builtin_scenarios() {
  static const std::vector<ScenarioInfo> list = [] {
    std::vector<ScenarioInfo> out;
    for (const Embedded& e : kBuiltin) {
      Scenario scenario;
      std::string error;
      if (!load_scenario_text(e.text, source_of(e.name), "builtin:", scenario, error)) {
        // The suite is part of the build; the tests load every file, so this is a bug.
        std::fprintf(stderr, "ahead: built-in scenario %s: %s\n", e.name, error.c_str());
        std::abort();
      }
      out.push_back({e.name, scenario.summary});
    }
    return out;
  }();
  return list;
}

bool make_builtin_scenario(const std::string& name, Episode& out, std::string& error) {
  const char* text = builtin_scenario_text(name);
  if (text == nullptr) {
    error = "unknown scenario '" + name + "' (known:";
    for (const Embedded& e : kBuiltin) error += std::string(" ") + e.name;
    error += ")";
    return false;
  }
  Scenario scenario;
  if (!load_scenario_text(text, source_of(name), "builtin:", scenario, error)) return false;
  out = std::move(scenario.episode);
  return true;
}

}  // namespace ahead::sim
