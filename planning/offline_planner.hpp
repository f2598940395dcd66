// The offline planner backend: deterministic, no network, the default.
//
// Brain: for each option, route progress along the route hint (how much closer the
// path's end is to the goal, measured along the route) minus a risk penalty from S_k,
// plus a hysteresis bonus for keeping the previous direction (no flip-flopping). STOP
// once the robot is within stop_distance_m of the route's last sub-goal.
// Blocked-path recovery: while the robot makes no route progress (stalled), the
// direction it keeps choosing costs more the longer the stall lasts and loses its
// hysteresis bonus, so another candidate wins instead of waiting indefinitely; the
// direction it left keeps that cost until progress (no flip-flopping back), and the new
// one gets its own grace. A robot stalled within blocked_stop_distance_m of the goal
// (someone stands there) STOPs.
//
// Cerebellum: turn/forward primitives along the path's keypoints in straight legs (turns
// in 15 deg steps, forwards in 0.25 m steps), then, for each risk event of a person (R_k), a WAIT before
// the robot would enter the event's segment during its window, long enough to enter
// after it. Where waiting is not enough (the event lasts past the forecast horizon) or
// would take longer than detour_patience_s, a detour: the event's keypoints are moved
// sideways past the people near them, on the side whose free space (the keypoints'
// free_left_m / free_right_m) has room for it, and that event is no longer waited for.
// Where no side has room, a slower approach: up to the segment, then WAIT and leave the
// rest to the next decision.
#pragma once

#include "hal/mission.hpp"
#include "planning/decision.hpp"

namespace ahead::planning {

struct OfflineBrainParams {
  double risk_penalty_m[kRiskLevels] = {0.0, 0.4, 1.5, 4.0};  // per level of S_k
  double hysteresis_bonus_m = 0.4;
  double hysteresis_angle_rad = 0.6;  // "the same direction" as the previous choice
  double stop_distance_m = 1.0;       // STOP this close to the goal (success: within 3 m)
  double subgoal_reached_m = 1.0;
  // Blocked-path recovery (see above).
  double progress_step_m = 0.3;          // route progress of at least this ends a stall
  double stall_grace_s = 6.0;            // a stall shorter than this costs nothing (the Cerebellum waits less)
  double stall_cost_mps = 0.25;          // then the stalled direction costs this per second ...
  double stall_cost_max_m = 6.0;         // ... up to this
  double blocked_stop_distance_m = 2.0;  // STOP this close to the goal after ...
  double blocked_stop_after_s = 6.0;     // ... a stall this long
};

// The Brain's memory between decisions (kept by its worker).
struct BrainMemory {
  size_t route_index = 0;  // the next sub-goal not yet reached
  bool has_previous = false;
  double previous_bearing_rad = 0.0;  // world-frame direction of the previous choice
  // Route progress: the least remaining route distance so far and when it was reached
  // (by progress_step_m or more); a stall is the time since (the blocked STOP's clock).
  bool has_progress = false;
  double best_remaining_m = 0.0;
  int64_t progress_stamp_ns = 0;
  // The stall cost's clock: since progress, or since the choice last left a stalled
  // direction. That direction keeps the cost it had then (until progress), so the new
  // choice is not given up at once for it.
  int64_t direction_since_ns = 0;
  bool has_left_direction = false;
  double left_bearing_rad = 0.0, left_cost_m = 0.0;
};

// Advances the next-sub-goal index past the sub-goals the robot is within reached_m of,
// and past the next one while the robot is already on the leg after it (within
// reached_m of that leg); never backwards, never past the last one.
void advance_route_index(const hal::Mission& mission, double x_m, double y_m, double reached_m, size_t& index) noexcept;

class OfflineBrain {
 public:
  explicit OfflineBrain(const OfflineBrainParams& params = {}) : params_(params) {}
  BrainDecision decide(const DecisionContext& context, const hal::Mission& mission, BrainMemory& memory) const noexcept;
  // Distance to the goal along the route from p, given the next sub-goal index: via that
  // sub-goal, or joining the leg after it (the way to the leg counted twice).
  static double route_distance_m(const hal::Mission& mission, size_t route_index, double x_m, double y_m) noexcept;
  const OfflineBrainParams& params() const { return params_; }

 private:
  OfflineBrainParams params_;
};

struct OfflineCerebellumParams {
  double cruise_mps = 0.5;          // the executor's forward speed
  double turn_radps = 1.0;          // the executor's turn rate
  double event_margin_s = 0.5;      // enter an event's segment this long after it ends
  double zone_padding_m = 0.5;      // the segment extends this far before and after (the PRA cylinder)
  double min_turn_deg = 7.5;        // smaller heading changes are not turned
  double leg_tolerance_m = 0.07;    // keypoints this close to a straight leg are passed on it
  double detour_patience_s = 6.0;   // a wait longer than this is driven around instead
  double detour_clearance_m = 0.8;  // a detour passes people's centres at least this far from the robot's
  double detour_reach_m = 1.0;      // people this close to an event's keypoints are the ones it is about
};

class OfflineCerebellum {
 public:
  explicit OfflineCerebellum(const OfflineCerebellumParams& params = {}) : params_(params) {}
  Script write(const DecisionContext& context, size_t option) const noexcept;
  const OfflineCerebellumParams& params() const { return params_; }

 private:
  // Moves keypoints [first, last] sideways past the people near them (on the side with
  // room; the keypoint before and after by half as much) and marks them shifted; false:
  // no side has room, nobody to pass, or another detour moved one of them already.
  bool plan_detour(const DecisionContext& context, const perception::CandidatePath& path, size_t first, size_t last,
                   std::array<hal::Point2, kKeypoints>& keypoints,
                   std::array<bool, kKeypoints>& shifted) const noexcept;

  OfflineCerebellumParams params_;
};

}  // namespace ahead::planning
