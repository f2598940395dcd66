// The eight built-in scenarios as C++ code (how they were defined before
// scenarios/builtin/*.yaml): tests compare the files' episodes with these.
#pragma once

#include <string>

#include "sim_hal/episode.hpp"

namespace ahead::sim::testing {

// false for an unknown name.
bool make_reference_scenario(const std::string& name, Episode& out);

}  // namespace ahead::sim::testing
