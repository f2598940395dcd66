// A built-in scenario for closed-loop tests; a test failure (not a crash) if it is unknown.
#pragma once

#include <string>

#include <gtest/gtest.h>

#include "sim_hal/scenarios.hpp"

namespace ahead::test {

inline sim::Episode builtin_scenario(const std::string& name) {
  sim::Episode e;
  std::string error;
  EXPECT_TRUE(sim::make_builtin_scenario(name, e, error)) << error;
  return e;
}

}  // namespace ahead::test
