// What crosses between the loop and the planner threads: the decision context (the
// loop -> Brain and Cerebellum workers), the Brain's decision word and the Cerebellum
// scripts (workers -> the loop's selector). All fixed size, tagged with the context id.
#pragma once

#include <atomic>
#include <cstdint>

#include "hal/types.hpp"
#include "perception/types.hpp"
#include "planning/action_script.hpp"
#include "planning/risk_schema.hpp"
#include "rt/versioned_slot.hpp"

namespace ahead::planning {

enum class DecisionReason : uint8_t { kStart, kWaypointReached, kRiskRising, kMaxAge, kScriptDone, kNoPlan, kBlocked };
const char* decision_reason_name(DecisionReason reason);

// One candidate as the planners see it: the path (keypoints, D_k) and its risk (S_k, R_k).
struct PathOption {
  perception::CandidatePath path;
  TacticalSummary summary;
  rt::FixedVector<RiskEvent, kMaxEventsPerPath> events;
};

// A tracked person near the robot at the context's time (world frame), for detours.
struct PersonNearby {
  hal::Point2 position;
  hal::Point2 velocity_mps;
};
inline constexpr size_t kMaxContextPeople = 8;  // the nearest ones

// What the robot did since the previous context, from odometry: the Brain's previous plan
// as executed, not as asked for (the reflex may have held it, the fallback replaced it).
struct ExecutedSteps {
  double driven_m = 0.0;
  double turned_left_rad = 0.0;
  double turned_right_rad = 0.0;
  double stood_s = 0.0;        // not moving (waits, holds, the fallback)
  double reflex_held_s = 0.0;  // the safety reflex held the plan
  double fallback_s = 0.0;     // no plan: the safe fallback's WAIT
  void add(const ExecutedSteps& o) noexcept {
    driven_m += o.driven_m;
    turned_left_rad += o.turned_left_rad;
    turned_right_rad += o.turned_right_rad;
    stood_s += o.stood_s;
    reflex_held_s += o.reflex_held_s;
    fallback_s += o.fallback_s;
  }
};

struct DecisionContext {
  uint64_t id = 0;  // increases with every context the loop publishes; 0 = none
  int64_t stamp_ns = 0;
  DecisionReason reason = DecisionReason::kStart;
  hal::Pose2D pose;
  double speed_mps = 0.0;
  bool risk_available = true;  // false in the "without PRA" ablation: S_k, R_k withheld
  rt::FixedVector<PathOption, kMaxPaths> options;
  rt::FixedVector<PersonNearby, kMaxContextPeople> people;  // nearest first
  ExecutedSteps executed;                                   // since the previous context
};

// The Brain's answer as one atomic word: context id (48 bits) | choice (8) | kind (8).
struct BrainDecision {
  enum class Kind : uint8_t { kNone = 0, kPath = 1, kStop = 2 };
  uint64_t context_id = 0;
  uint8_t choice = 0;  // path index for kPath
  Kind kind = Kind::kNone;

  uint64_t pack() const noexcept {
    return (context_id << 16) | (static_cast<uint64_t>(choice) << 8) | static_cast<uint64_t>(kind);
  }
  static BrainDecision unpack(uint64_t word) noexcept {
    return {word >> 16, static_cast<uint8_t>((word >> 8) & 0xff), static_cast<Kind>(word & 0xff)};
  }
};

class BrainDecisionWord {
 public:
  void publish(const BrainDecision& d) noexcept { word_.store(d.pack(), std::memory_order_release); }
  BrainDecision read() const noexcept { return BrainDecision::unpack(word_.load(std::memory_order_acquire)); }
  void clear() noexcept { word_.store(0, std::memory_order_release); }

 private:
  std::atomic<uint64_t> word_{0};
  static_assert(std::atomic<uint64_t>::is_always_lock_free);
};

// A Cerebellum's script for path `path_index` of context `context_id`.
struct ScriptRecord {
  uint64_t context_id = 0;
  uint8_t path_index = 0;
  Script script;
  perception::CandidatePath path;  // what the script was written for (world frame)
};

using ScriptPool = rt::SlotPool<ScriptRecord, kMaxPaths>;

}  // namespace ahead::planning
