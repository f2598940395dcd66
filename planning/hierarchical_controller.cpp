#include "planning/hierarchical_controller.hpp"

#include <algorithm>
#include <cmath>

namespace ahead::planning {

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
  reflex_holding_ = false;
  last_risk_stamp_ = 0;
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
    double best = 1.0;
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
      if (level > plan_level_ && level >= RiskLevel::kMedium) {
        decision_pending_ = true;
        pending_reason_ = DecisionReason::kRiskRising;
        // A new high-risk event on the plan: it is no longer valid (safe fallback until
        // the planners answer the new context).
        if (level == RiskLevel::kHigh) {
          executor_.clear();
          follower_.clear();
          ++stats_.plans_invalidated;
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
    workers_.cerebellum_channel(k).submit(now_ns);
  }
  cerebellum_context_ = ctx.id;
  ++stats_.cerebellum_rounds;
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
    if (executing()) ++stats_.plan_revisions;
    follower_.clear();
    executor_.start(record.script, ctx->pose, odometry);
  } else {
    if (executing()) ++stats_.plan_revisions;
    executor_.clear();
    follower_.start(option.path);
  }
  used_decision_ = plan_context_ = d.context_id;
  plan_start_ns_ = ctx->stamp_ns;  // a plan's age counts from what it was planned on
  plan_level_ = option.summary.level;
  plan_waypoint_ = option.path.waypoint;
  const double bearing = std::atan2(option.path.waypoint.y_m - ctx->pose.y_m, option.path.waypoint.x_m - ctx->pose.x_m);
  if (has_plan_direction_ && std::abs(hal::wrap_angle(bearing - plan_bearing_rad_)) > params_.switch_angle_rad) {
    ++stats_.brain_switches;
  }
  has_plan_direction_ = true;
  plan_bearing_rad_ = bearing;
  stats_.decision_latency.record(now_ns - ctx->stamp_ns);
  ++stats_.plans_selected;
  return true;
}

hal::VelocityCommand HierarchicalController::step(int64_t now_ns, double dt_s, const hal::OdometrySample& odometry,
                                                  const perception::PerceptionOutputs& perception, const RiskSet* risk,
                                                  bool inputs_fresh) noexcept {
  inputs_fresh_ = inputs_fresh;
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
    executor_.clear();
    follower_.clear();
    decision_pending_ = true;
    pending_reason_ = DecisionReason::kMaxAge;
  }

  if (executor_.active()) {
    MotionExecutor::Output out = executor_.advance(odometry);
    if (!out.done) {  // the reflex judges the primitive that runs this tick
      const bool hold = reflex_hold(perception, odometry.pose, executor_.intended(odometry));
      stats_.reflex_stops += hold;
      note_reflex(now_ns, hold);
      out = executor_.command(odometry, dt_s, hold);
    }
    if (out.stop_episode) {
      cmd.stop_episode = true;
      return cmd;
    }
    cmd = out.command;
    if (out.done) {
      stats_.plans_blocked += out.blocked;
      decision_pending_ = true;
      pending_reason_ = DecisionReason::kScriptDone;
    }
  } else if (follower_.active()) {
    bool done = false, blocked = false;
    cmd = follower_.step(odometry, dt_s, done, blocked);
    const bool hold = reflex_hold(perception, odometry.pose, cmd);
    note_reflex(now_ns, hold);
    if (hold) {
      ++stats_.reflex_stops;
      cmd.linear_mps = cmd.angular_radps = 0.0;
    }
    if (done) {
      stats_.plans_blocked += blocked;
      decision_pending_ = true;
      pending_reason_ = DecisionReason::kScriptDone;
    }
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
    if (log_) log_->push(rt::LogLevel::kDebug, now_ns, "fallback {}: no valid plan, waiting", stats_.fallbacks);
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
