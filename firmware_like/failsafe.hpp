// The failsafe supervisor (pure core; its RT shell is firmware_like/supervisor_stage.hpp):
// it has the last word on the command that leaves the loop each tick. States, PX4
// commander style:
//   NOMINAL   the agent's command goes to the base (clamped to the base's limits); a late
//             one (its stage overran, or the tick ran past its deadline) is replaced by
//             the last valid command for one tick, then ramped down.
//   DEGRADED  an input went stale (odometry, camera), the agent overran repeatedly, or the
//             planner stopped answering: ramp to zero at the base's deceleration and hold.
//             Back to NOMINAL once every cause has been clear for recover_after_ns; to
//             SAFE_STOP when a stale input or the overruns last degraded_timeout_ns.
//   SAFE_STOP a worker thread died, the base reports e-stop or a fault or is lost, the operator
//             sent an e-stop, or DEGRADED lasted too long: ramp to zero, hold zero; latched
//             until clear().
// An operator's stop command (hold) ramps to zero and holds in any state, until start.
// Every transition has a reason, a time stamp, and is counted. Deterministic, RT-safe.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "hal/base.hpp"
#include "hal/types.hpp"

namespace ahead::firmware {

enum class FailsafeState : uint8_t { kNominal, kDegraded, kSafeStop };
enum class FailsafeReason : uint8_t {
  kNone,
  kOdometryStale,        // odometry older than max_odometry_age_ns
  kCameraStale,          // no usable scan for max_scan_age_ns (frozen camera, unusable frames)
  kRepeatedOverrun,      // overruns_to_degraded late agent commands in a row
  kPlannerUnresponsive,  // a planner request in flight longer than max_request_age_ns
  kWorkerFault,          // a worker thread died (exception caught at its barrier)
  kBaseEstop,            // the base reports its emergency stop
  kBaseFault,            // the base reports a latched fault
  kBaseLost,             // the base stopped answering (hal::BaseState::kLost)
  kDegradedTooLong,      // a stale input or the overruns lasted degraded_timeout_ns
  kRecovered,            // every cause clear for recover_after_ns
  kCleared,              // clear(): the operator released a SAFE_STOP
  kOperatorEstop,        // an e-stop command (DDS), latched until clear-faults
  kCount
};
const char* failsafe_state_name(FailsafeState state);
const char* failsafe_reason_name(FailsafeReason reason);

struct FailsafeParams {
  int64_t max_odometry_age_ns = 100'000'000;    // 2 periods
  int64_t max_scan_age_ns = 150'000'000;        // a camera period (100 ms) and a tick
  int64_t max_request_age_ns = 5'000'000'000;   // = controller max_answer_age_ns (resolve_shared)
  uint32_t overruns_to_degraded = 3;            // late agent commands in a row
  int64_t degraded_timeout_ns = 2'000'000'000;  // stale input / overruns this long -> SAFE_STOP
  int64_t recover_after_ns = 1'000'000'000;     // causes clear this long -> NOMINAL
  double decel_mps2 = 1.0;                      // the base's (resolve_shared)
  double angular_decel_radps2 = 4.0;            // the base's (resolve_shared)
};

// What the supervisor judges, each tick, against the tick's release time.
struct FailsafeInputs {
  int64_t now_ns = 0;  // the tick's release
  double period_s = 0.05;
  hal::VelocityCommand proposal;  // the agent's command
  bool proposal_on_time = true;   // false: its stage overran or the tick passed its deadline
  int64_t odometry_stamp_ns = 0;
  bool check_scan = false;             // the agent uses the camera
  int64_t scan_stamp_ns = 0;           // the newest usable scan
  int64_t planner_request_age_ns = 0;  // oldest planner request in flight (0: none)
  bool workers_healthy = true;
  hal::BaseStatus base;
  bool operator_estop = false;  // an e-stop command is latched
  bool operator_hold = false;   // a stop command holds the robot
};

struct FailsafeTransition {
  int64_t t_ns = 0;
  FailsafeState from = FailsafeState::kNominal;
  FailsafeState to = FailsafeState::kNominal;
  FailsafeReason reason = FailsafeReason::kNone;
};

struct FailsafeStats {
  static constexpr size_t kMaxLogged = 32;
  uint64_t transitions = 0;
  std::array<FailsafeTransition, kMaxLogged> log{};  // the first kMaxLogged transitions
  FailsafeTransition last;                           // the newest (valid when transitions > 0)
  uint64_t late_commands = 0;                        // agent commands not used (overrun, tick deadline)
  uint64_t held_commands = 0;                        // ticks that repeated the last valid command instead
  uint64_t invalid_commands = 0;                     // non-finite agent commands (never sent)
  uint64_t clamped_commands = 0;                     // agent commands outside the base's limits (clamped)
  uint64_t degraded_ticks = 0;
  uint64_t safe_stop_ticks = 0;
  uint64_t operator_hold_ticks = 0;  // ticks a stop command held the robot
  size_t logged() const { return transitions < kMaxLogged ? static_cast<size_t>(transitions) : kMaxLogged; }
};

class FailsafeSupervisor {
 public:
  void configure(const FailsafeParams& params, const hal::BaseLimits& limits) noexcept;
  void reset() noexcept;  // NOMINAL, nothing sent yet, stats cleared
  // The command to send this tick.
  hal::VelocityCommand step(const FailsafeInputs& in) noexcept;
  // The operator releases a SAFE_STOP (to NOMINAL; a cause still present trips it again).
  void clear(int64_t now_ns) noexcept;

  FailsafeState state() const noexcept { return state_; }
  const FailsafeStats& stats() const noexcept { return stats_; }

 private:
  void enter(FailsafeState to, FailsafeReason reason, int64_t now_ns) noexcept;
  hal::VelocityCommand ramp_down(double period_s) const noexcept;

  FailsafeParams params_;
  hal::BaseLimits limits_;
  FailsafeState state_ = FailsafeState::kNominal;
  FailsafeStats stats_;
  hal::VelocityCommand last_sent_;   // what the previous tick sent (the ramp starts there)
  hal::VelocityCommand last_valid_;  // the agent's last on-time command
  uint32_t late_in_row_ = 0;
  int64_t escalating_since_ns_ = -1;  // a stale input or the overruns since (-1: none)
  int64_t clear_since_ns_ = -1;       // every cause clear since (-1: a cause is active)
};

}  // namespace ahead::firmware
