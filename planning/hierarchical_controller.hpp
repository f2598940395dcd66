// The hierarchical controller in the loop (RT side of the planner): publishes decision
// contexts to the Brain and Cerebellum workers when a decision is due, picks up what
// they answered (never waiting in real-time mode), selects the script of the Brain's
// choice for the freshest context that has both, keeps the current one while it is
// valid, falls back to WAIT (and, much later, STOP) otherwise, applies the safety reflex
// and runs the motion executor. Everything is counted.
//
// Decisions are due at the start, when the plan is done or blocked, when the robot
// reaches a route sub-goal, when the risk level of the path being executed rises, and at
// least every max_decision_age_ns. Ablations: without the Cerebellum, the Brain's path
// runs on the plain path follower; without PRA, contexts carry no S_k / R_k.
#pragma once

#include <cstdint>
#include <numbers>

#include "hal/mission.hpp"
#include "perception/handoff.hpp"
#include "planning/decision.hpp"
#include "planning/motion_executor.hpp"
#include "planning/path_follower.hpp"
#include "planning/planner_workers.hpp"
#include "planning/risk_schema.hpp"
#include "planning/safety_reflex.hpp"
#include "rt/latency_histogram.hpp"
#include "rt/log_ring.hpp"

namespace ahead::planning {

// Why the safe fallback (WAIT in place) was entered: what ended the plan before the
// next one was ready. Counted per reason (ControllerStats::fallbacks_by_reason).
enum class FallbackReason : uint8_t {
  kScriptDone,   // the script finished before the next plan was selected
  kBlocked,      // the executor gave a primitive up (it took far longer than it should)
  kHeld,         // the safety reflex held the plan longer than hold_patience_ns
  kInvalidated,  // a new high-risk event on the plan that the rest of its script would meet
  kExpired,      // the plan was older than max_plan_age_ns
};
inline constexpr size_t kFallbackReasons = static_cast<size_t>(FallbackReason::kExpired) + 1;
const char* fallback_reason_name(FallbackReason reason);  // "script_done", "blocked", ...

struct ControllerParams {
  int64_t max_decision_age_ns = 3'000'000'000;
  int64_t min_decision_interval_ns = 500'000'000;
  double subgoal_trigger_m = 1.0;
  int64_t max_plan_age_ns = 12'000'000'000;         // a plan older than this (from its context's stamp) is dropped
  int64_t max_answer_age_ns = 5'000'000'000;        // an answer for an older context is never executed
  int64_t fallback_stop_after_ns = 10'000'000'000;  // WAIT this long in fallback, then STOP
  // A plan the safety reflex holds this long without a break is given up (the way is
  // blocked: someone stands in it), so the Brain decides again instead of waiting on it.
  int64_t hold_patience_ns = 4'000'000'000;
  // A new high-risk event invalidates the running script only where the rest of it
  // would come within this of the event's keypoints during its window (plus margin).
  double invalidate_radius_m = 0.6;
  double invalidate_margin_s = 0.5;
  double switch_angle_rad = std::numbers::pi / 4;  // a new choice this different is a Brain switch
  bool use_cerebellum = true;
  bool risk_available = true;
  ExecutorParams executor;
  ReflexParams reflex;
  PathFollowerParams follower;
};

struct ControllerStats {
  uint64_t contexts = 0;
  uint64_t cerebellum_rounds = 0;  // contexts the Cerebellum workers got
  uint64_t brain_answers = 0;
  uint64_t brain_errors = 0;  // backend errors and invalid answers
  uint64_t cerebellum_errors = 0;
  uint64_t replay_mismatches = 0;  // answers (either role) that left the replayed recording
  uint64_t plans_selected = 0;
  uint64_t plan_revisions = 0;     // a running plan replaced by a newer one
  uint64_t plans_blocked = 0;      // abandoned by the executor (the way stayed blocked)
  uint64_t plans_invalidated = 0;  // dropped for a new high-risk event on them
  uint64_t plans_kept = 0;         // a new high-risk event the rest of the script keeps clear of
  uint64_t plans_held = 0;         // given up after the reflex held them hold_patience_ns
  uint64_t handovers = 0;          // no Brain answer yet: the newest script for the plan's direction took over
  uint64_t fallbacks = 0;          // entries into the safe fallback
  std::array<uint64_t, kFallbackReasons> fallbacks_by_reason{};
  uint64_t fallback_ticks = 0;
  uint64_t fallback_stops = 0;      // fallbacks that lasted into STOP
  uint64_t reflex_stops = 0;        // ticks the safety reflex held the robot
  uint64_t stale_inputs_ticks = 0;  // ... of them because its inputs were stale (it fails closed)
  uint64_t stale_answers = 0;       // Brain answers rejected: their context older than max_answer_age_ns
  uint64_t brain_switches = 0;
  rt::LatencyHistogram decision_latency;  // context published -> the Brain's choice for it executed
};

class HierarchicalController {
 public:
  HierarchicalController(PlannerWorkers& workers, const ControllerParams& params, const hal::BaseLimits& limits);
  void reset(const hal::Mission& mission) noexcept;  // a new episode (set-up time)
  // Fallback and safety-reflex events are logged here (the loop's ring; null: counted only).
  void set_log(rt::LogRing* log) noexcept { log_ = log; }
  // One tick: everything above. now_ns: the tick's release time (never a sensor's stamp).
  // risk may be null (no PRA running). inputs_fresh false (odometry or perception stale):
  // the reflex fails closed and holds the robot.
  hal::VelocityCommand step(int64_t now_ns, double dt_s, const hal::OdometrySample& odometry,
                            const perception::PerceptionOutputs& perception, const RiskSet* risk,
                            bool inputs_fresh = true) noexcept;

  const ControllerStats& stats() const { return stats_; }
  bool executing() const { return executor_.active() || follower_.active(); }
  const MotionExecutor& executor() const { return executor_; }  // the script being run (tests)
  uint64_t plan_context() const { return plan_context_; }       // the plan's context (0: none yet)
  const DecisionContext& last_context() const { return contexts_[latest_slot_]; }
  const BrainDecision& brain_decision() const { return decision_; }  // the newest Brain answer the loop has seen
  // The context of the plan being executed (null: none, or no longer kept).
  const DecisionContext* plan_context_record() const {
    return plan_context_ == 0 ? nullptr : context_by_id(plan_context_);
  }

 private:
  bool decision_due(int64_t now_ns, const hal::OdometrySample& odometry,
                    const perception::PerceptionOutputs& perception, const RiskSet* risk) noexcept;
  void publish_context(int64_t now_ns, const hal::OdometrySample& odometry,
                       const perception::PerceptionOutputs& perception, const RiskSet* risk) noexcept;
  void poll_workers(int64_t now_ns) noexcept;
  bool try_select(int64_t now_ns, const hal::OdometrySample& odometry, bool& stop_episode) noexcept;
  bool try_handover(int64_t now_ns, const hal::OdometrySample& odometry) noexcept;
  bool script_meets_events(const hal::Pose2D& pose, const PathRisk& risk, const perception::CandidatePath& path,
                           double behind_s) const noexcept;
  void plan_finished(int64_t now_ns, bool blocked) noexcept;
  void give_up_if_held_too_long(int64_t now_ns, double dt_s, bool hold) noexcept;
  // What every newly selected plan records (Brain selection or handover).
  void adopt_plan(const DecisionContext& context, const PathOption& option) noexcept;
  void end_plan(FallbackReason why, int64_t now_ns) noexcept {
    executor_.clear();
    follower_.clear();
    plan_end_ = why;
    plan_end_ns_ = now_ns;
  }
  bool reflex_hold(const perception::PerceptionOutputs& perception, const hal::Pose2D& pose,
                   const hal::VelocityCommand& command) noexcept {
    if (!inputs_fresh_) {  // fail closed: what the reflex would judge against is out of date
      ++stats_.stale_inputs_ticks;
      return true;
    }
    return reflex_.should_stop(perception.sogm(), perception.tracks, perception.detections, pose, command) ||
           reflex_.near_contact(perception.scan.depth(), pose, command);
  }
  void note_reflex(int64_t now_ns, bool hold) noexcept {
    if (hold && !reflex_holding_ && log_) log_->push(rt::LogLevel::kDebug, now_ns, "safety reflex: holding the robot");
    reflex_holding_ = hold;
  }
  const DecisionContext* context_by_id(uint64_t id) const noexcept;
  // Adds the motion since the last tick to executed_ (what the next context reports).
  void note_executed(const hal::Pose2D& pose, double dt_s) noexcept;

  PlannerWorkers& workers_;
  rt::LogRing* log_ = nullptr;
  ControllerParams params_;
  hal::BaseLimits limits_;
  hal::Mission mission_;
  MotionExecutor executor_;
  PathFollower follower_;
  SafetyReflex reflex_;
  ControllerStats stats_;

  // The last few contexts published (the selector needs the one the Brain answered).
  static constexpr size_t kContextHistory = 4;
  std::array<DecisionContext, kContextHistory> contexts_{};
  size_t latest_slot_ = 0;
  uint64_t next_context_id_ = 1;
  int64_t last_context_ns_ = 0;
  DecisionReason pending_reason_ = DecisionReason::kStart;
  bool decision_pending_ = true;
  size_t subgoal_index_ = 0;

  uint64_t visible_brain_ = 0;               // newest context whose Brain answer is visible
  BrainDecision decision_;                   // that answer (read from the word when it became visible)
  static constexpr double kSamePathM = 1.0;  // paths whose waypoints are this close go the same way
  std::array<uint64_t, kMaxPaths> visible_cerebellum_{};
  std::array<ScriptRecord, kMaxPaths> visible_scripts_{};  // each path's newest visible script
  uint64_t used_decision_ = 0;                             // newest Brain decision turned into a plan
  uint64_t cerebellum_context_ = 0;                        // newest context the Cerebellum workers got
  uint64_t plan_context_ = 0;
  int64_t plan_start_ns_ = 0;
  RiskLevel plan_level_ = RiskLevel::kNone;
  hal::Point2 plan_waypoint_;
  bool has_plan_direction_ = false;
  double plan_bearing_rad_ = 0.0;
  bool in_fallback_ = false;
  bool plan_kept_ = false;  // the plan runs on through a high-risk event: every new risk set is checked
  // The script a handover started (context 0: none): the Brain's answer for that context
  // runs it on if it chose that path, and never restarts it.
  uint64_t handover_context_ = 0;
  uint8_t handover_path_ = 0;
  FallbackReason plan_end_ = FallbackReason::kScriptDone;  // what ended the last plan
  int64_t plan_end_ns_ = 0;
  int64_t held_ns_ = 0;  // the reflex's current hold of the plan
  int64_t fallback_since_ns_ = 0;
  bool reflex_holding_ = false;  // for logging the start of a hold only
  bool inputs_fresh_ = true;     // this tick's
  int64_t last_risk_stamp_ = 0;
  ExecutedSteps executed_;  // since the last context
  hal::Pose2D last_pose_;
  bool has_last_pose_ = false;
  static constexpr double kStandingMps = 0.05;    // slower than this (and ...
  static constexpr double kStandingRadps = 0.05;  // ... turning slower than this) counts as standing
};

}  // namespace ahead::planning
