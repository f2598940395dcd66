#include "planning/motion_executor.hpp"

#include <algorithm>
#include <cmath>

namespace ahead::planning {

void MotionExecutor::start(const Script& script, const hal::OdometrySample& odometry) noexcept {
  script_ = script;
  index_ = 0;
  active_ = !script.empty();
  if (active_) begin_primitive(odometry);
}

void MotionExecutor::begin_primitive(const hal::OdometrySample& odometry) noexcept {
  start_pose_ = odometry.pose;
  elapsed_s_ = 0.0;
}

double MotionExecutor::nominal_s(const Primitive& p) const noexcept {
  switch (p.action) {
    case Action::kForward: return p.value / params_.cruise_mps;
    case Action::kTurnLeft:
    case Action::kTurnRight: return p.value * M_PI / 180.0 / params_.turn_radps;
    case Action::kWait: return p.value;
    case Action::kStop: return 0.0;
  }
  return 0.0;
}

MotionExecutor::Output MotionExecutor::step(const hal::OdometrySample& odometry, double dt_s, bool hold) noexcept {
  Output out;
  out.command.stamp_ns = odometry.stamp_ns;
  if (!active_) {
    out.done = true;
    return out;
  }
  // Finish primitives that are complete (several may complete in one tick: WAIT(0)).
  for (int guard = 0; guard < static_cast<int>(kMaxScriptPrimitives) + 1; ++guard) {
    const Primitive& p = script_[index_];
    bool complete = false;
    const hal::Pose2D& pose = odometry.pose;
    switch (p.action) {
      case Action::kForward: {
        const double along = (pose.x_m - start_pose_.x_m) * std::cos(start_pose_.yaw_rad) +
                             (pose.y_m - start_pose_.y_m) * std::sin(start_pose_.yaw_rad);
        complete = along >= p.value - 0.02;
        break;
      }
      case Action::kTurnLeft:
      case Action::kTurnRight: {
        const double target = start_pose_.yaw_rad + (p.action == Action::kTurnLeft ? 1 : -1) * p.value * M_PI / 180.0;
        complete = std::abs(hal::wrap_angle(target - pose.yaw_rad)) < params_.turn_tolerance_rad;
        break;
      }
      case Action::kWait: complete = elapsed_s_ >= p.value; break;
      case Action::kStop:
        out.stop_episode = true;
        out.command.stop_episode = true;
        out.done = true;
        active_ = false;
        return out;
    }
    if (!complete && elapsed_s_ > std::max(params_.min_timeout_s, params_.timeout_factor * nominal_s(p))) {
      out.blocked = out.done = true;  // the way is blocked: give the script up
      active_ = false;
      return out;
    }
    if (!complete) break;
    if (++index_ == script_.size()) {
      out.done = true;
      active_ = false;
      return out;
    }
    begin_primitive(odometry);
  }

  const Primitive& p = script_[index_];
  if (!hold || p.action == Action::kWait) elapsed_s_ += dt_s;  // a held primitive's clock pauses
  if (hold) return out;  // zero velocity this tick
  const hal::VelocityCommand sp = setpoint(p, odometry.pose);
  out.command.linear_mps = sp.linear_mps;
  out.command.angular_radps = sp.angular_radps;
  return out;
}

hal::VelocityCommand MotionExecutor::intended(const hal::OdometrySample& odometry) const noexcept {
  hal::VelocityCommand cmd;
  if (const Primitive* p = current()) cmd = setpoint(*p, odometry.pose);
  cmd.stamp_ns = odometry.stamp_ns;
  return cmd;
}

hal::VelocityCommand MotionExecutor::setpoint(const Primitive& p, const hal::Pose2D& pose) const noexcept {
  hal::VelocityCommand cmd;
  switch (p.action) {
    case Action::kForward: {
      const double along = (pose.x_m - start_pose_.x_m) * std::cos(start_pose_.yaw_rad) +
                           (pose.y_m - start_pose_.y_m) * std::sin(start_pose_.yaw_rad);
      const double remaining = p.value - along;
      // Slow down for the end of the step: v^2 = 2 a d.
      const double v_stop = std::sqrt(2.0 * limits_.max_linear_accel_mps2 * std::max(0.0, remaining));
      cmd.linear_mps = std::min({params_.cruise_mps, v_stop + 0.05, limits_.max_linear_mps});
      cmd.angular_radps = std::clamp(params_.heading_gain * hal::wrap_angle(start_pose_.yaw_rad - pose.yaw_rad),
                                     -limits_.max_angular_radps, limits_.max_angular_radps);
      break;
    }
    case Action::kTurnLeft:
    case Action::kTurnRight: {
      const double target = start_pose_.yaw_rad + (p.action == Action::kTurnLeft ? 1 : -1) * p.value * M_PI / 180.0;
      const double error = hal::wrap_angle(target - pose.yaw_rad);
      const double w_stop = std::sqrt(2.0 * limits_.max_angular_accel_radps2 * std::abs(error));
      const double w = std::min({params_.turn_radps, w_stop, limits_.max_angular_radps});
      cmd.angular_radps = error > 0 ? w : -w;
      break;
    }
    case Action::kWait:
    case Action::kStop: break;
  }
  return cmd;
}

}  // namespace ahead::planning
