// The steady-state window the timing gates and the micro-benchmarks measure, one table
// for both: corridor_oncoming (seed 1) after kWarmupLoopTicks, then the same 6 s (120 loop
// ticks) for every stage, the camera-rate ones running on every second loop tick.
#pragma once

#include <string_view>

namespace ahead::timing {

// 4.5 s: the first plans are executing, the static map exists, the oncoming person has
// just come into view (tracked from here, the robot waits and moves on, the reflex holds).
inline constexpr int kWarmupLoopTicks = 90;

struct WindowStage {
  const char* name;  // timing::stage_name()
  int ticks;         // of the stage, measured
};
// Sized so that the whole `timing` label takes well under 3 minutes on 2 cores
// (perception, the longest gate, about 15 s under callgrind).
inline constexpr WindowStage kWindowStages[] = {
    {"perception", 60}, {"forecast", 60}, {"pra", 60}, {"controller", 120}, {"supervisor", 120},
};

inline const WindowStage* find_window_stage(std::string_view name) {
  for (const WindowStage& s : kWindowStages) {
    if (name == s.name) return &s;
  }
  return nullptr;
}

}  // namespace ahead::timing
