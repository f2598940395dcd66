// Fault injection (`ahead episode --inject KIND@SECONDS`): what can be made to fail on the
// simulated HAL and in the loop, and when. The simulated HAL applies its own kinds
// (SimWorld::schedule_faults); the composition root applies the others (threads, stages).
// Times are on the episode's clock, so in lockstep every injection is deterministic.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>

namespace ahead::sim {

enum class FaultKind : uint8_t {
  kOdometryFreeze,  // HAL: odometry stops updating (same stamp, same pose)
  kCameraFreeze,    // HAL: no new panorama
  kCameraNan,       // HAL: every depth pixel of every new panorama is NaN
  kWorkerThrow,     // loop: the next planner (else mapping) worker call throws
  kLlmHang,         // loop: planner requests never come back (lockstep: never visible)
  kStageOverrun,    // loop: the agent stage takes 1.5 budgets on every tick (1 ms without a budget)
  kBaseEstop,       // HAL: the base's emergency stop is pressed (and stays pressed)
  kCount
};
inline constexpr std::array<const char*, static_cast<size_t>(FaultKind::kCount)> kFaultKindNames = {
    "odometry-freeze", "camera-freeze", "camera-nan", "worker-throw", "llm-hang", "stage-overrun", "base-estop"};
inline const char* fault_kind_name(FaultKind kind) { return kFaultKindNames[static_cast<size_t>(kind)]; }
// The kinds the simulated HAL applies itself.
inline bool is_hal_fault(FaultKind kind) {
  return kind == FaultKind::kOdometryFreeze || kind == FaultKind::kCameraFreeze || kind == FaultKind::kCameraNan ||
         kind == FaultKind::kBaseEstop;
}

struct FaultInjection {
  FaultKind kind = FaultKind::kOdometryFreeze;
  int64_t at_ns = 0;  // episode time at which it starts (it lasts until the end)
};
inline constexpr size_t kMaxFaultInjections = 8;

// "KIND@SECONDS", e.g. "camera-freeze@12.5"; false with a one-line reason.
bool parse_fault_injection(const std::string& text, FaultInjection& out, std::string& error);

}  // namespace ahead::sim
