// Scenario files (YAML). Rejected: "fuzz:LINE: FIELD: why" or "fuzz: why"; accepted: a
// world within its limits (a map, at most kMaxPeople people, the robot and goal in free
// space).
#include <cstdint>
#include <string>

#include "fuzz/fuzz_check.hpp"
#include "sim_hal/scenario_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace ahead::sim;
  const std::string text(reinterpret_cast<const char*>(data), size);
  Scenario scenario;
  std::string error;
  if (!load_scenario_text(text, "fuzz", "scenario:", scenario, error)) {
    FUZZ_CHECK(error.rfind("fuzz", 0) == 0 && one_line(error), error);
    return 0;
  }
  const Episode& e = scenario.episode;
  FUZZ_CHECK(e.map != nullptr, "an accepted world has a map");
  FUZZ_CHECK(e.people.size() <= kMaxPeople, "too many people");
  FUZZ_CHECK(e.map->is_free({e.start.x_m, e.start.y_m}), "the robot starts in a wall");
  FUZZ_CHECK(e.map->is_free(e.goal_m), "the goal is in a wall");
  return 0;
}
