// What a run recording says about its run (the header) and `ahead replay`: the
// controller re-run from a recording on the replayed HAL (no simulator, no LLM: the
// offline planners recompute, LLM answers come from the recorded exchanges), every
// tick's outputs checked bit for bit.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "firmware_like/parameters.hpp"
#include "firmware_like/run_record.hpp"
#include "hal/mission.hpp"
#include "sim_hal/faults.hpp"

namespace ahead::firmware {

struct RunHeader {
  std::string agent;
  uint64_t seed = 0;
  std::string episode_id;
  bool real_time = false;   // paced on the monotonic clock (its timing recorded and replayed)
  bool perception = false;  // ran even where the agent does not need it
  bool llm = false;         // the planners asked an LLM (their exchanges are in the file)
  Parameters params;        // every tunable, resolved
  hal::Mission mission;
  std::vector<sim::FaultInjection> faults;
};

std::string run_header_yaml(const RunHeader& header);
// false with a one-line reason (a missing or bad field, parameters that do not load).
[[nodiscard]] bool parse_run_header(const std::string& yaml, RunHeader& out, std::string& error);

struct ReplayReport {
  RunHeader header;
  uint64_t recorded_ticks = 0;
  uint64_t replayed_ticks = 0;  // ticks whose outputs matched
  std::string divergence;       // the first difference ("tick N (t=...): ..."); empty: none
  std::string end_yaml;         // the recording's end record (its metrics); empty: cut short
  bool truncated = false;
  uint64_t last_good_offset = 0;
  bool lost_ticks = false;       // a real-time recording lost ticks from ...
  uint64_t lost_ticks_from = 0;  // ... this tick on: replayed up to it
  bool overflowed = false;       // a tick past a recording capacity: replayed up to it
  uint64_t overflowed_tick = 0;
  uint64_t ticks_in_file = 0;  // before the cuts above
  double wall_s = 0.0;
};

// Loads and replays a recording. false with a one-line error when the file cannot be
// used (unreadable, corrupt, cut short without allow_truncated); true when it ran, with
// report.divergence telling whether every tick matched.
[[nodiscard]] bool replay_run(const std::string& path, bool allow_truncated, ReplayReport& report, std::string& error);

}  // namespace ahead::firmware
