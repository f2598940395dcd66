#include "planning/hierarchical_controller.hpp"

#include <algorithm>
#include <cmath>

namespace ahead::planning {

const char* fallback_reason_name(FallbackReason reason) {
  switch (reason) {
    case FallbackReason::kScriptDone: return "script_done";
    case FallbackReason::kBlocked: return "blocked";
    case FallbackReason::kHeld: return "held";
    case FallbackReason::kInvalidated: return "invalidated";
    case FallbackReason::kExpired: return "expired";
  }
  return "?";
}

HierarchicalController::HierarchicalController(PlannerWorkers& workers, const ControllerParams& params,
                                               const hal::BaseLimits& limits)
    : workers_(workers),
      params_(params),
      limits_(limits),
      executor_(params.executor, limits),
      follower_(params.follower, limits),
      reflex_([&] {
        ReflexParams reflex = params.reflex;
        reflex.brake_mps2 = limits.max_linear_accel_mps2;  // how hard this base can stop
        reflex.robot_radius_m = limits.radius_m;
        return reflex;
      }()) {}

void HierarchicalController::reset(const hal::Mission& mission) noexcept {
  mission_ = mission;
  executor_.clear();
  follower_.clear();
  stats_ = ControllerStats{};
  contexts_ = {};
  latest_slot_ = 0;
  next_context_id_ = 1;
  last_context_ns_ = 0;
  pending_reason_ = DecisionReason::kStart;
  decision_pending_ = true;
  subgoal_index_ = 0;
  visible_brain_ = 0;
  decision_ = BrainDecision{};
  visible_cerebellum_ = {};
  for (ScriptRecord& r : visible_scripts_) r = ScriptRecord{};
  used_decision_ = plan_context_ = cerebellum_context_ = 0;
  plan_start_ns_ = 0;
  plan_level_ = RiskLevel::kNone;
  has_plan_direction_ = false;
  in_fallback_ = false;
  fallback_since_ns_ = 0;
  plan_end_ = FallbackReason::kScriptDone;
  plan_end_ns_ = 0;
  plan_kept_ = false;
  handover_context_ = 0;
  handover_path_ = 0;
  held_ns_ = 0;
  reflex_holding_ = false;
  last_risk_stamp_ = 0;
  executed_ = ExecutedSteps{};
  has_last_pose_ = false;
}

void HierarchicalController::note_executed(const hal::Pose2D& pose, double dt_s) noexcept {
  if (has_last_pose_) {
    const double moved_m = std::hypot(pose.x_m - last_pose_.x_m, pose.y_m - last_pose_.y_m);
    const double turned_rad = hal::wrap_angle(pose.yaw_rad - last_pose_.yaw_rad);
    executed_.driven_m += moved_m;
    (turned_rad > 0 ? executed_.turned_left_rad : executed_.turned_right_rad) += std::abs(turned_rad);
    if (moved_m < kStandingMps * dt_s && std::abs(turned_rad) < kStandingRadps * dt_s) executed_.stood_s += dt_s;
    if (reflex_holding_ && executing()) executed_.reflex_held_s += dt_s;
    if (in_fallback_) executed_.fallback_s += dt_s;
  }
  last_pose_ = pose;
  has_last_pose_ = true;
}

const DecisionContext* HierarchicalController::context_by_id(uint64_t id) const noexcept {
  for (const DecisionContext& c : contexts_) {
    if (c.id == id) return &c;
  }
  return nullptr;
}

void HierarchicalController::poll_workers(int64_t now_ns) noexcept {
  PlannerAck ack;
  if (workers_.brain_channel().poll(now_ns, ack)) {
    visible_brain_ = std::max(visible_brain_, ack.context_id);
    if (ack.status == PlannerStatus::kOk) {
      // Keep the decision now: the word holds this answer until the Brain gets the next
      // context, whose answer would overwrite it (in wall time, before it is visible).
      decision_ = workers_.decision().read();
      ++stats_.brain_answers;
    } else if (ack.status != PlannerStatus::kNoOption) {
      ++stats_.brain_errors;
      if (ack.status == PlannerStatus::kReplayMismatch) ++stats_.replay_mismatches;
      decision_pending_ = true;  // ask again rather than wait for the next trigger
      pending_reason_ = DecisionReason::kNoPlan;
    }
  }
  for (size_t k = 0; k < kMaxPaths; ++k) {
    if (!workers_.cerebellum_channel(k).poll(now_ns, ack)) continue;
    visible_cerebellum_[k] = std::max(visible_cerebellum_[k], ack.context_id);
    // Keep the script now, as the Brain's decision above: the worker's next context
    // overwrites its slot in wall time, before that answer is visible. The worker is idle
    // on this channel until the next submit, so the slot holds this answer's script whole.
    ScriptRecord record;
    if (ack.status == PlannerStatus::kOk && workers_.scripts().try_read(k, record) == rt::SlotRead::kOk) {
      visible_scripts_[k] = record;
    }
    if (planner_failed(ack.status)) ++stats_.cerebellum_errors;
    if (ack.status == PlannerStatus::kReplayMismatch) ++stats_.replay_mismatches;
  }
}

bool HierarchicalController::decision_due(int64_t now_ns, const hal::OdometrySample& odometry,
                                          const perception::PerceptionOutputs& perception,
                                          const RiskSet* risk) noexcept {
  const hal::Pose2D& pose = odometry.pose;
  if (!decision_pending_ && now_ns - last_context_ns_ >= params_.max_decision_age_ns) {
    decision_pending_ = true;
    pending_reason_ = DecisionReason::kMaxAge;
  }
  const auto& route = mission_.route;
  if (subgoal_index_ < route.size() && std::hypot(route[subgoal_index_].x_m - pose.x_m,
                                                  route[subgoal_index_].y_m - pose.y_m) < params_.subgoal_trigger_m) {
    ++subgoal_index_;
    decision_pending_ = true;
    pending_reason_ = DecisionReason::kWaypointReached;
  }
  // Risk rising on the path being executed: the new risk set's path toward the same
  // waypoint (the nearest, within 1 m) has a higher level than at the decision.
  const perception::PathSet& paths = perception.paths;
  if (executing() && params_.risk_available && risk != nullptr && risk->stamp_ns > last_risk_stamp_ &&
      risk->frame_sequence == paths.frame_sequence && risk->paths.size() == paths.paths.size()) {
    last_risk_stamp_ = risk->stamp_ns;
    double best = kSamePathM;
    size_t same = paths.paths.size();
    for (size_t k = 0; k < paths.paths.size(); ++k) {
      const double d = std::hypot(paths.paths[k].waypoint.x_m - plan_waypoint_.x_m,
                                  paths.paths[k].waypoint.y_m - plan_waypoint_.y_m);
      if (d < best) {
        best = d;
        same = k;
      }
    }
    if (same < paths.paths.size()) {
      const RiskLevel level = risk->paths[same].summary.level;
      // A plan kept through a high-risk event: every new risk set is checked against it.
      if (plan_kept_ && level == RiskLevel::kHigh && executor_.active() &&
          script_meets_events(pose, risk->paths[same], paths.paths[same],
                              static_cast<double>(now_ns - risk->stamp_ns) * 1e-9)) {
        end_plan(FallbackReason::kInvalidated, now_ns);
        ++stats_.plans_invalidated;
        decision_pending_ = true;
        pending_reason_ = DecisionReason::kRiskRising;
      } else if (level > plan_level_ && level >= RiskLevel::kMedium) {
        decision_pending_ = true;
        pending_reason_ = DecisionReason::kRiskRising;
        // A new high-risk event on the plan: a script that would meet it is no longer
        // valid (safe fallback until the planners answer the new context, or the newest
        // script for the same direction takes over); one that keeps clear of it runs on.
        // The path follower (no Cerebellum) has no timeline to check: always dropped.
        if (level == RiskLevel::kHigh) {
          const double behind_s = static_cast<double>(now_ns - risk->stamp_ns) * 1e-9;
          if (follower_.active() || script_meets_events(pose, risk->paths[same], paths.paths[same], behind_s)) {
            end_plan(FallbackReason::kInvalidated, now_ns);
            ++stats_.plans_invalidated;
          } else {
            ++stats_.plans_kept;
            plan_kept_ = true;
          }
        }
      }
      plan_level_ = std::max(plan_level_, level);
    }
  }
  return decision_pending_;
}

void HierarchicalController::publish_context(int64_t now_ns, const hal::OdometrySample& odometry,
                                             const perception::PerceptionOutputs& perception,
                                             const RiskSet* risk) noexcept {
  const perception::PathSet& paths = perception.paths;
  const size_t slot = (latest_slot_ + 1) % kContextHistory;
  DecisionContext& ctx = contexts_[slot];
  ctx.id = next_context_id_++;
  ctx.stamp_ns = now_ns;
  ctx.reason = pending_reason_;
  ctx.pose = odometry.pose;
  ctx.speed_mps = odometry.linear_mps;
  ctx.executed = executed_;
  executed_ = ExecutedSteps{};
  const bool risk_matches =
      risk != nullptr && risk->frame_sequence == paths.frame_sequence && risk->paths.size() == paths.paths.size();
  ctx.risk_available = params_.risk_available && risk_matches;
  ctx.options.clear();
  for (size_t k = 0; k < paths.paths.size(); ++k) {
    PathOption option;
    option.path = paths.paths[k];
    if (ctx.risk_available) {
      option.summary = risk->paths[k].summary;
      option.events = risk->paths[k].events;
    }
    ctx.options.push_back(option);
  }
  // The nearest tracked people, nearest first (sorted by distance, ties by track order).
  ctx.people.clear();
  std::array<std::pair<double, size_t>, kMaxTracks> by_distance{};
  size_t tracked = 0;
  for (size_t i = 0; i < perception.tracks.tracks.size() && tracked < by_distance.size(); ++i) {
    const perception::Track& t = perception.tracks.tracks[i];
    by_distance[tracked++] = {std::hypot(t.position.x_m - ctx.pose.x_m, t.position.y_m - ctx.pose.y_m), i};
  }
  std::sort(by_distance.begin(), by_distance.begin() + static_cast<std::ptrdiff_t>(tracked));
  for (size_t j = 0; j < tracked && !ctx.people.full(); ++j) {
    const perception::Track& t = perception.tracks.tracks[by_distance[j].second];
    ctx.people.push_back({t.position, t.velocity_mps});
  }
  latest_slot_ = slot;
  last_context_ns_ = now_ns;
  decision_pending_ = false;
  ++stats_.contexts;

  workers_.brain_channel().request_buffer() = ctx;
  workers_.brain_channel().submit(now_ns);
  if (!params_.use_cerebellum) return;
  for (size_t k = 0; k < kMaxPaths; ++k) {
    if (workers_.cerebellum_channel(k).busy()) return;  // still on an older context: skip this one
  }
  for (size_t k = 0; k < kMaxPaths; ++k) {
    CerebellumRequest& r = workers_.cerebellum_channel(k).request_buffer();
    r.context_id = ctx.id;
    r.stamp_ns = ctx.stamp_ns;
    r.pose = ctx.pose;
    r.speed_mps = ctx.speed_mps;
    r.risk_available = ctx.risk_available;
    r.has_option = k < ctx.options.size();
    r.option_index = static_cast<uint8_t>(k);
    if (r.has_option) r.option = ctx.options[k];
    r.people = ctx.people;
    workers_.cerebellum_channel(k).submit(now_ns);
  }
  cerebellum_context_ = ctx.id;
  ++stats_.cerebellum_rounds;
}

// Walks the rest of the running script from the robot's pose at the executor's speeds
// and checks it against the path's people events (level medium or more): true where a
// point of it comes within invalidate_radius_m of an event's keypoints inside the event's
// window (widened by invalidate_margin_s). behind_s: how old the risk set is.
bool HierarchicalController::script_meets_events(const hal::Pose2D& pose, const PathRisk& risk,
                                                 const perception::CandidatePath& path,
                                                 double behind_s) const noexcept {
  const Script& script = executor_.script();
  const ExecutorParams& ex = params_.executor;
  double t_s = 0.0, x = pose.x_m, y = pose.y_m, heading = pose.yaw_rad;
  auto meets = [&](double px, double py, double at_s) {
    for (const RiskEvent& e : risk.events) {
      if (e.source == ObstacleSource::kStatic || e.level < RiskLevel::kMedium) continue;
      const double from = e.t_start_s - behind_s - params_.invalidate_margin_s;
      const double until = e.t_end_s - behind_s + params_.invalidate_margin_s;
      if (at_s < from || (at_s > until && !e.lasts())) continue;  // a lasting event never ends
      for (size_t l = e.s_start; l <= e.s_end && l < kKeypoints; ++l) {
        const hal::Point2& k = path.keypoints[l].position;
        if (std::hypot(k.x_m - px, k.y_m - py) < params_.invalidate_radius_m) return true;
      }
    }
    return false;
  };
  if (meets(x, y, 0.0)) return true;
  for (size_t i = executor_.primitive_index(); i < script.size(); ++i) {
    const Primitive& p = script[i];
    const hal::Pose2D& target = executor_.target(i);
    if (p.action == Action::kWait) {  // (the current one: what is left of it)
      t_s += std::max(0.0, p.value - (i == executor_.primitive_index() ? executor_.elapsed_s() : 0.0));
    } else if (p.action == Action::kTurnLeft || p.action == Action::kTurnRight) {
      t_s += std::abs(hal::wrap_angle(target.yaw_rad - heading)) / ex.turn_radps;
      heading = target.yaw_rad;
    } else if (p.action == Action::kForward) {
      const double length = std::hypot(target.x_m - x, target.y_m - y);
      const int steps = std::max(1, static_cast<int>(std::ceil(length / 0.1)));
      for (int j = 1; j <= steps; ++j) {
        const double f = static_cast<double>(j) / steps;
        if (meets(x + f * (target.x_m - x), y + f * (target.y_m - y), t_s + f * length / ex.cruise_mps)) return true;
      }
      t_s += length / ex.cruise_mps;
      x = target.x_m;
      y = target.y_m;
      heading = target.yaw_rad;
    }
  }
  return false;
}

void HierarchicalController::adopt_plan(const DecisionContext& ctx, const PathOption& option) noexcept {
  plan_context_ = ctx.id;
  // A revision the same way keeps the reflex's hold running (decisions come every few
  // seconds; a hold of the way must outlast them to be noticed).
  if (!has_plan_direction_ || std::hypot(option.path.waypoint.x_m - plan_waypoint_.x_m,
                                         option.path.waypoint.y_m - plan_waypoint_.y_m) >= kSamePathM)
    held_ns_ = 0;
  plan_kept_ = false;
  plan_start_ns_ = ctx.stamp_ns;  // a plan's age counts from what it was planned on
  plan_level_ = option.summary.level;
  plan_waypoint_ = option.path.waypoint;
  const double bearing = std::atan2(option.path.waypoint.y_m - ctx.pose.y_m, option.path.waypoint.x_m - ctx.pose.x_m);
  if (has_plan_direction_ && std::abs(hal::wrap_angle(bearing - plan_bearing_rad_)) > params_.switch_angle_rad) {
    ++stats_.brain_switches;
  }
  has_plan_direction_ = true;
  plan_bearing_rad_ = bearing;
  ++stats_.plans_selected;
}

// No plan and the Brain has not answered yet: the newest script written for the plan's
// direction (a path to within kSamePathM of its waypoint) on a context at least as new as
// the end of the plan runs in its place: it saw what ended the plan, and the Brain chose
// that direction. Not after a plan given up as blocked or held (that direction is the
// one blocked), never for a context whose Brain answer is known. The Brain's answer, when
// it comes, runs the script on if it chose the same path, else replaces it.
bool HierarchicalController::try_handover(int64_t now_ns, const hal::OdometrySample& odometry) noexcept {
  if (!params_.use_cerebellum || !has_plan_direction_ || executing() || plan_end_ == FallbackReason::kHeld ||
      plan_end_ == FallbackReason::kBlocked)
    return false;
  const ScriptRecord* best = nullptr;
  const DecisionContext* best_context = nullptr;
  for (const ScriptRecord& record : visible_scripts_) {
    if (record.context_id <= plan_context_ || record.context_id <= used_decision_ ||
        record.context_id <= visible_brain_ || record.script.empty() || (best && record.context_id <= best->context_id))
      continue;
    const DecisionContext* ctx = context_by_id(record.context_id);
    if (ctx == nullptr || ctx->stamp_ns < plan_end_ns_ || now_ns - ctx->stamp_ns > params_.max_answer_age_ns ||
        record.path_index >= ctx->options.size())
      continue;
    if (std::hypot(record.path.waypoint.x_m - plan_waypoint_.x_m, record.path.waypoint.y_m - plan_waypoint_.y_m) >=
        kSamePathM)
      continue;
    best = &record;
    best_context = ctx;
  }
  if (best == nullptr) return false;
  executor_.start(best->script, best_context->pose, odometry);
  adopt_plan(*best_context, best_context->options[best->path_index]);
  handover_context_ = best->context_id;
  handover_path_ = best->path_index;
  ++stats_.handovers;
  return true;
}

void HierarchicalController::plan_finished(int64_t now_ns, bool blocked) noexcept {
  stats_.plans_blocked += blocked;
  plan_end_ = blocked ? FallbackReason::kBlocked : FallbackReason::kScriptDone;
  plan_end_ns_ = now_ns;
  decision_pending_ = true;
  pending_reason_ = blocked ? DecisionReason::kBlocked : DecisionReason::kScriptDone;
}

// The reflex's hold of a plan, tick by tick: once it has lasted hold_patience_ns without a
// break the plan is given up as blocked (someone stands in its way), and decided again.
void HierarchicalController::give_up_if_held_too_long(int64_t now_ns, double dt_s, bool hold) noexcept {
  // Ticks held because the inputs are stale are the failsafe's business, not a blocked way.
  held_ns_ = hold && inputs_fresh_ ? held_ns_ + static_cast<int64_t>(dt_s * 1e9) : 0;
  if (held_ns_ < params_.hold_patience_ns || !executing()) return;
  end_plan(FallbackReason::kHeld, now_ns);
  ++stats_.plans_held;
  held_ns_ = 0;
  decision_pending_ = true;
  pending_reason_ = DecisionReason::kBlocked;
}

bool HierarchicalController::try_select(int64_t now_ns, const hal::OdometrySample& odometry,
                                        bool& stop_episode) noexcept {
  const BrainDecision d = decision_;
  if (d.kind == BrainDecision::Kind::kNone || d.context_id <= used_decision_ || d.context_id > visible_brain_)
    return false;
  const DecisionContext* ctx = context_by_id(d.context_id);
  if (ctx == nullptr || (d.kind != BrainDecision::Kind::kStop && d.choice >= ctx->options.size())) {
    used_decision_ = d.context_id;  // evicted (far too late) or invalid
    return false;
  }
  if (now_ns - ctx->stamp_ns > params_.max_answer_age_ns) {  // too old to execute, a STOP too
    used_decision_ = d.context_id;
    ++stats_.stale_answers;
    if (log_) {
      log_->push(rt::LogLevel::kInfo, now_ns, "rejected a Brain answer {:.1f} s after its context (limit {:.1f} s)",
                 static_cast<double>(now_ns - ctx->stamp_ns) * 1e-9,
                 static_cast<double>(params_.max_answer_age_ns) * 1e-9);
    }
    return false;
  }
  if (d.kind == BrainDecision::Kind::kStop) {
    used_decision_ = d.context_id;
    stop_episode = true;
    return true;
  }
  const PathOption& option = ctx->options[d.choice];
  if (params_.use_cerebellum) {
    if (d.context_id > cerebellum_context_) {  // the Cerebellum was still busy: no scripts will come
      used_decision_ = d.context_id;
      return false;
    }
    const ScriptRecord& record = visible_scripts_[d.choice];
    if (record.context_id != d.context_id) {
      // Not there (yet): give the decision up if the path's Cerebellum has answered a
      // newer context or finished this one without a script; else wait for it.
      if (record.context_id > d.context_id || visible_cerebellum_[d.choice] >= d.context_id)
        used_decision_ = d.context_id;
      return false;
    }
    if (d.context_id == handover_context_ && d.choice == handover_path_) {  // handed over already: not restarted
      used_decision_ = d.context_id;
      stats_.decision_latency.record(now_ns - ctx->stamp_ns);
      return true;
    }
    if (executing()) ++stats_.plan_revisions;
    follower_.clear();
    executor_.start(record.script, ctx->pose, odometry);
  } else {
    if (executing()) ++stats_.plan_revisions;
    executor_.clear();
    follower_.start(option.path);
  }
  used_decision_ = d.context_id;
  adopt_plan(*ctx, option);
  stats_.decision_latency.record(now_ns - ctx->stamp_ns);  // the Brain's decisions (not handovers)
  return true;
}

hal::VelocityCommand HierarchicalController::step(int64_t now_ns, double dt_s, const hal::OdometrySample& odometry,
                                                  const perception::PerceptionOutputs& perception, const RiskSet* risk,
                                                  bool inputs_fresh) noexcept {
  inputs_fresh_ = inputs_fresh;
  note_executed(odometry.pose, dt_s);  // the last tick's motion, as its states left it
  poll_workers(now_ns);
  hal::VelocityCommand cmd;
  cmd.stamp_ns = now_ns;
  // Select before publishing: a new context restarts the Cerebellum workers, whose
  // writes must not race with reading the scripts of the previous one.
  bool stop_episode = false;
  try_select(now_ns, odometry, stop_episode);
  if (stop_episode) {
    executor_.clear();
    follower_.clear();
    cmd.stop_episode = true;
    return cmd;
  }
  const bool interval_ok = stats_.contexts == 0 || now_ns - last_context_ns_ >= params_.min_decision_interval_ns;
  if (decision_due(now_ns, odometry, perception, risk) && interval_ok && !perception.paths.paths.empty() &&
      !workers_.brain_channel().busy()) {
    publish_context(now_ns, odometry, perception, risk);
  }
  if (executing() && now_ns - plan_start_ns_ > params_.max_plan_age_ns) {  // too old to trust
    end_plan(FallbackReason::kExpired, now_ns);
    decision_pending_ = true;
    pending_reason_ = DecisionReason::kMaxAge;
  }
  try_handover(now_ns, odometry);

  if (executor_.active()) {
    MotionExecutor::Output out = executor_.advance(odometry);
    if (!out.done) {  // the reflex judges the primitive that runs this tick
      const bool hold = reflex_hold(perception, odometry.pose, executor_.intended(odometry));
      stats_.reflex_stops += hold;
      note_reflex(now_ns, hold);
      out = executor_.command(odometry, dt_s, hold);
      give_up_if_held_too_long(now_ns, dt_s, hold);
    }
    if (out.stop_episode) {
      cmd.stop_episode = true;
      return cmd;
    }
    cmd = out.command;
    if (out.done) plan_finished(now_ns, out.blocked);
  } else if (follower_.active()) {
    bool done = false, blocked = false;
    cmd = follower_.step(odometry, dt_s, done, blocked);
    const bool hold = reflex_hold(perception, odometry.pose, cmd);
    note_reflex(now_ns, hold);
    if (hold) {
      ++stats_.reflex_stops;
      cmd.linear_mps = cmd.angular_radps = 0.0;
    }
    if (done) plan_finished(now_ns, blocked);
    give_up_if_held_too_long(now_ns, dt_s, hold);
  }

  if (executing() || stats_.plans_selected == 0) {  // (before the first plan: the start-up wait)
    in_fallback_ = false;
    return cmd;
  }
  // Safe fallback: WAIT in place; after fallback_stop_after_ns it counts as a STOP.
  cmd.linear_mps = cmd.angular_radps = 0.0;
  if (!in_fallback_) {
    in_fallback_ = true;
    fallback_since_ns_ = now_ns;
    ++stats_.fallbacks;
    ++stats_.fallbacks_by_reason[static_cast<size_t>(plan_end_)];
    if (log_) {
      log_->push(rt::LogLevel::kDebug, now_ns, "fallback {} ({}): no valid plan, waiting", stats_.fallbacks,
                 fallback_reason_name(plan_end_));
    }
  } else if (now_ns - fallback_since_ns_ >= params_.fallback_stop_after_ns &&
             now_ns - fallback_since_ns_ - static_cast<int64_t>(dt_s * 1e9) < params_.fallback_stop_after_ns) {
    ++stats_.fallback_stops;
    if (log_) {
      log_->push(rt::LogLevel::kInfo, now_ns, "fallback: no plan for {:.1f} s, counted as a STOP",
                 static_cast<double>(params_.fallback_stop_after_ns) * 1e-9);
    }
  }
  ++stats_.fallback_ticks;
  return cmd;
}

}  // namespace ahead::planning
