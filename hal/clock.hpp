// hal::Clock: the time source a HAL provides to the loop. The interface lives in rt/
// because the executive (below the HAL in the dependency order) schedules on it.
#pragma once

#include "rt/clock.hpp"

namespace ahead::hal {
using Clock = rt::Clock;
using MonotonicClock = rt::MonotonicClock;
}  // namespace ahead::hal
