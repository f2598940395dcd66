// The static task table: every stage of the loop, its budget, its rate group and what
// happens to a late result. The composition roots register stages from here only.
// Budgets are for one core of the 2-core development VM at the default sizes
// (perception + forecast <= 6 ms per tick in the worst case, issue 4).
#pragma once

#include "rt/executive.hpp"

namespace ahead::firmware {

enum class Task : uint8_t { kSim, kSense, kScan, kWaypoints, kTracking, kForecast, kMapping, kPra, kAgent, kCount };

// Perception runs at the camera rate: every kPerceptionDivisor-th 50 ms tick (10 Hz).
inline constexpr uint32_t kPerceptionDivisor = 2;
inline constexpr uint32_t kPerceptionPhase = 1;

inline rt::StageSpec task_spec(Task task) {
  using rt::OverrunPolicy;
  constexpr int64_t us = 1'000;
  switch (task) {
    case Task::kSim: return {.name = "sim"};
    case Task::kSense: return {.name = "sense", .budget_ns = 500 * us};
    case Task::kScan:
      return {.name = "scan", .budget_ns = 2'500 * us, .divisor = kPerceptionDivisor, .phase = kPerceptionPhase,
              .grouped = true};
    case Task::kWaypoints:
      return {.name = "waypoints", .budget_ns = 1'000 * us, .divisor = kPerceptionDivisor, .phase = kPerceptionPhase,
              .overrun = OverrunPolicy::kReusePrevious, .grouped = true};
    case Task::kTracking:
      return {.name = "tracking", .budget_ns = 1'000 * us, .divisor = kPerceptionDivisor, .phase = kPerceptionPhase,
              .overrun = OverrunPolicy::kReusePrevious, .grouped = true};
    case Task::kForecast:
      return {.name = "forecast", .budget_ns = 1'500 * us, .divisor = kPerceptionDivisor, .phase = kPerceptionPhase,
              .overrun = OverrunPolicy::kReusePrevious, .grouped = true};
    case Task::kMapping:
      return {.name = "mapping", .budget_ns = 300 * us, .divisor = kPerceptionDivisor, .phase = kPerceptionPhase,
              .grouped = true};
    case Task::kPra:
      return {.name = "pra", .budget_ns = 1'000 * us, .divisor = kPerceptionDivisor, .phase = kPerceptionPhase};
    case Task::kAgent: return {.name = "agent", .budget_ns = 2'000 * us};
    case Task::kCount: break;
  }
  return {};
}

}  // namespace ahead::firmware
