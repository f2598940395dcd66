#include "firmware_like/failsafe.hpp"

#include <algorithm>
#include <cmath>

namespace ahead::firmware {

const char* failsafe_state_name(FailsafeState state) {
  switch (state) {
    case FailsafeState::kNominal: return "NOMINAL";
    case FailsafeState::kDegraded: return "DEGRADED";
    case FailsafeState::kSafeStop: return "SAFE_STOP";
  }
  return "?";
}

const char* failsafe_reason_name(FailsafeReason reason) {
  switch (reason) {
    case FailsafeReason::kNone: return "none";
    case FailsafeReason::kOdometryStale: return "odometry_stale";
    case FailsafeReason::kCameraStale: return "camera_stale";
    case FailsafeReason::kRepeatedOverrun: return "repeated_overrun";
    case FailsafeReason::kPlannerUnresponsive: return "planner_unresponsive";
    case FailsafeReason::kWorkerFault: return "worker_fault";
    case FailsafeReason::kBaseEstop: return "base_estop";
    case FailsafeReason::kBaseFault: return "base_fault";
    case FailsafeReason::kBaseLost: return "base_lost";
    case FailsafeReason::kDegradedTooLong: return "degraded_too_long";
    case FailsafeReason::kRecovered: return "recovered";
    case FailsafeReason::kCleared: return "cleared";
    case FailsafeReason::kOperatorEstop: return "operator_estop";
    case FailsafeReason::kCount: break;
  }
  return "?";
}

void FailsafeSupervisor::configure(const FailsafeParams& params, const hal::BaseLimits& limits) noexcept {
  params_ = params;
  limits_ = limits;
  reset();
}

void FailsafeSupervisor::reset() noexcept {
  state_ = FailsafeState::kNominal;
  stats_ = FailsafeStats{};
  last_sent_ = last_valid_ = hal::VelocityCommand{};
  late_in_row_ = 0;
  escalating_since_ns_ = clear_since_ns_ = -1;
}

void FailsafeSupervisor::enter(FailsafeState to, FailsafeReason reason, int64_t now_ns) noexcept {
  stats_.last = {now_ns, state_, to, reason};
  if (stats_.transitions < FailsafeStats::kMaxLogged) stats_.log[static_cast<size_t>(stats_.transitions)] = stats_.last;
  ++stats_.transitions;
  state_ = to;
  // Back to NOMINAL: a late tick now holds what was just sent (about zero), not the
  // command from before the fault.
  if (to == FailsafeState::kNominal) {
    last_valid_ = last_sent_;
    last_valid_.stop_episode = false;
  }
}

void FailsafeSupervisor::clear(int64_t now_ns) noexcept {
  if (state_ != FailsafeState::kSafeStop) return;
  enter(FailsafeState::kNominal, FailsafeReason::kCleared, now_ns);
  escalating_since_ns_ = clear_since_ns_ = -1;
  late_in_row_ = 0;
}

// One period closer to standing, at the base's decelerations, from what was sent last.
hal::VelocityCommand FailsafeSupervisor::ramp_down(double period_s) const noexcept {
  auto toward_zero = [](double v, double step) { return v > 0.0 ? std::max(0.0, v - step) : std::min(0.0, v + step); };
  hal::VelocityCommand out;
  out.linear_mps = toward_zero(last_sent_.linear_mps, params_.decel_mps2 * period_s);
  out.angular_radps = toward_zero(last_sent_.angular_radps, params_.angular_decel_radps2 * period_s);
  return out;
}

hal::VelocityCommand FailsafeSupervisor::step(const FailsafeInputs& in) noexcept {
  // The agent's command: valid (finite, then clamped to the limits) and on time, or not.
  const hal::VelocityCommand& p = in.proposal;
  const bool finite = std::isfinite(p.linear_mps) && std::isfinite(p.angular_radps);
  stats_.invalid_commands += !finite;
  const bool usable = finite && in.proposal_on_time;
  if (!in.proposal_on_time) ++stats_.late_commands;
  late_in_row_ = usable ? 0 : late_in_row_ + 1;
  hal::VelocityCommand proposal = p;
  if (usable) {
    proposal.linear_mps = std::clamp(p.linear_mps, -limits_.max_reverse_mps, limits_.max_linear_mps);
    proposal.angular_radps = std::clamp(p.angular_radps, -limits_.max_angular_radps, limits_.max_angular_radps);
    stats_.clamped_commands += proposal.linear_mps != p.linear_mps || proposal.angular_radps != p.angular_radps;
  }

  // Causes, against the tick's release time.
  const bool odometry_stale = in.now_ns - in.odometry_stamp_ns > params_.max_odometry_age_ns;
  const bool camera_stale = in.check_scan && in.now_ns - in.scan_stamp_ns > params_.max_scan_age_ns;
  const bool overruns = late_in_row_ >= params_.overruns_to_degraded;
  const bool planner_stuck = in.planner_request_age_ns > params_.max_request_age_ns;
  const bool escalating = odometry_stale || camera_stale || overruns;
  FailsafeReason degrade = FailsafeReason::kNone;
  if (odometry_stale) {
    degrade = FailsafeReason::kOdometryStale;
  } else if (camera_stale) {
    degrade = FailsafeReason::kCameraStale;
  } else if (overruns) {
    degrade = FailsafeReason::kRepeatedOverrun;
  } else if (planner_stuck) {
    degrade = FailsafeReason::kPlannerUnresponsive;
  }
  FailsafeReason stop = FailsafeReason::kNone;
  if (in.operator_estop) {
    stop = FailsafeReason::kOperatorEstop;
  } else if (!in.workers_healthy) {
    stop = FailsafeReason::kWorkerFault;
  } else if (in.base.state == hal::BaseState::kEStop) {
    stop = FailsafeReason::kBaseEstop;
  } else if (in.base.state == hal::BaseState::kFault) {
    stop = FailsafeReason::kBaseFault;
  } else if (in.base.state == hal::BaseState::kLost) {
    stop = FailsafeReason::kBaseLost;
  }
  escalating_since_ns_ = escalating ? (escalating_since_ns_ < 0 ? in.now_ns : escalating_since_ns_) : -1;
  const bool any_cause = degrade != FailsafeReason::kNone || stop != FailsafeReason::kNone;
  clear_since_ns_ = any_cause ? -1 : (clear_since_ns_ < 0 ? in.now_ns : clear_since_ns_);

  // Transitions.
  if (state_ != FailsafeState::kSafeStop) {
    if (stop != FailsafeReason::kNone) {
      enter(FailsafeState::kSafeStop, stop, in.now_ns);
    } else if (state_ == FailsafeState::kNominal && degrade != FailsafeReason::kNone) {
      enter(FailsafeState::kDegraded, degrade, in.now_ns);
    } else if (state_ == FailsafeState::kDegraded && escalating &&
               in.now_ns - escalating_since_ns_ >= params_.degraded_timeout_ns) {
      enter(FailsafeState::kSafeStop, FailsafeReason::kDegradedTooLong, in.now_ns);
    } else if (state_ == FailsafeState::kDegraded && clear_since_ns_ >= 0 &&
               in.now_ns - clear_since_ns_ >= params_.recover_after_ns) {
      enter(FailsafeState::kNominal, FailsafeReason::kRecovered, in.now_ns);
    }
  }

  // The command.
  hal::VelocityCommand out;
  if (in.operator_hold) {
    out = ramp_down(in.period_s);
    ++stats_.operator_hold_ticks;
  } else if (state_ == FailsafeState::kNominal && usable) {
    out = proposal;
    last_valid_ = proposal;
  } else if (state_ == FailsafeState::kNominal && late_in_row_ == 1) {
    out = last_valid_;  // one late tick: keep going as before (no stop-go jerk)
    out.stop_episode = false;
    ++stats_.held_commands;
  } else {
    out = ramp_down(in.period_s);
  }
  stats_.degraded_ticks += state_ == FailsafeState::kDegraded;
  stats_.safe_stop_ticks += state_ == FailsafeState::kSafeStop;
  // A STOP (the agent declares arrival) always passes, late or not: it asks for zero.
  if (finite && p.stop_episode) {
    out = hal::VelocityCommand{};
    out.stop_episode = true;
  }
  out.stamp_ns = in.now_ns;
  last_sent_ = out;
  return out;
}

}  // namespace ahead::firmware
