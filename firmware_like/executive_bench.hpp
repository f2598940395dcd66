// Executive bench: the executive on the real monotonic clock with one synthetic stage
// that busy-works for a fixed time, measured cyclictest-style (wake-up latency =
// actual - planned release). Runs on its own thread so RT setup (SCHED_FIFO, affinity)
// applies to the measured loop only.
#pragma once

#include <cstdint>

#include "rt/latency_histogram.hpp"
#include "rt/rt_setup.hpp"

namespace ahead::firmware {

struct ExecutiveBenchConfig {
  int64_t period_ns = 1'000'000;
  uint64_t ticks = 2000;
  int64_t load_ns = 100'000;  // synthetic work per tick
  int64_t budget_ns = 0;      // stage budget; <= 0: half the period
  rt::RtSetupRequest rt;
};

struct ExecutiveBenchReport {
  ExecutiveBenchConfig config;
  uint64_t ticks = 0;
  uint64_t misses = 0;       // stage runs past the budget
  uint64_t cycle_slips = 0;  // releases skipped because a tick ran past the next one
  rt::LatencyHistogram wakeup_latency;
  rt::LatencyHistogram stage_time;
  rt::RtSetupReport rt_setup;
  rt::KernelInfo kernel;
  double wall_s = 0.0;
  const char* error = nullptr;  // the executive refused the set-up (static message); nothing ran
};

ExecutiveBenchReport run_executive_bench(const ExecutiveBenchConfig& config);

}  // namespace ahead::firmware
