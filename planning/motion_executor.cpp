#include "planning/motion_executor.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace ahead::planning {
namespace {
constexpr double kTurnFirstRad = 0.5;  // a FORWARD target this far off the heading: turn in place first
}  // namespace

void MotionExecutor::start(const Script& script, const hal::Pose2D& origin,
                           const hal::OdometrySample& odometry) noexcept {
  script_ = script;
  index_ = 0;
  active_ = !script.empty();
  hal::Pose2D pose = origin;
  for (size_t i = 0; i < script.size(); ++i) {
    const Primitive& p = script[i];
    if (p.action == Action::kForward) {
      pose.x_m += p.value * std::cos(pose.yaw_rad);
      pose.y_m += p.value * std::sin(pose.yaw_rad);
    } else if (p.action == Action::kTurnLeft || p.action == Action::kTurnRight) {
      pose.yaw_rad =
          hal::wrap_angle(pose.yaw_rad + (p.action == Action::kTurnLeft ? 1 : -1) * p.value * std::numbers::pi / 180.0);
    }
    targets_[i] = pose;
  }
  if (active_) begin_primitive(odometry);
}

void MotionExecutor::begin_primitive(const hal::OdometrySample&) noexcept { elapsed_s_ = 0.0; }

double MotionExecutor::nominal_s(const Primitive& p) const noexcept {
  switch (p.action) {
    case Action::kForward: return p.value / params_.cruise_mps;
    case Action::kTurnLeft:
    case Action::kTurnRight: return p.value * std::numbers::pi / 180.0 / params_.turn_radps;
    case Action::kWait: return p.value;
    case Action::kStop: return 0.0;
  }
  return 0.0;
}

MotionExecutor::Output MotionExecutor::step(const hal::OdometrySample& odometry, double dt_s, bool hold) noexcept {
  const Output out = advance(odometry);
  return out.done ? out : command(odometry, dt_s, hold);
}

MotionExecutor::Output MotionExecutor::advance(const hal::OdometrySample& odometry) noexcept {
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
        // Reached, or passed: the target lies behind the robot along the leg's heading.
        const hal::Pose2D& t = targets_[index_];
        const double ahead = (t.x_m - pose.x_m) * std::cos(t.yaw_rad) + (t.y_m - pose.y_m) * std::sin(t.yaw_rad);
        complete = ahead <= 0.02 || std::hypot(t.x_m - pose.x_m, t.y_m - pose.y_m) <= 0.03;
        break;
      }
      case Action::kTurnLeft:
      case Action::kTurnRight:
        complete = std::abs(hal::wrap_angle(targets_[index_].yaw_rad - pose.yaw_rad)) < params_.turn_tolerance_rad;
        break;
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
  return out;
}

MotionExecutor::Output MotionExecutor::command(const hal::OdometrySample& odometry, double dt_s, bool hold) noexcept {
  Output out;
  out.command.stamp_ns = odometry.stamp_ns;
  if (!active_) {
    out.done = true;
    return out;
  }
  const Primitive& p = script_[index_];
  if (!hold || p.action == Action::kWait) elapsed_s_ += dt_s;  // a held primitive's clock pauses
  if (hold) return out;                                        // zero velocity this tick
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
  const hal::Pose2D& t = targets_[index_];
  auto turn_to = [&](double heading) {
    const double error = hal::wrap_angle(heading - pose.yaw_rad);
    const double w_stop = std::sqrt(2.0 * limits_.max_angular_accel_radps2 * std::abs(error));
    const double w = std::min({params_.turn_radps, w_stop, limits_.max_angular_radps});
    cmd.angular_radps = error > 0 ? w : -w;
    return error;
  };
  switch (p.action) {
    case Action::kForward: {
      const double dx = t.x_m - pose.x_m, dy = t.y_m - pose.y_m, distance = std::hypot(dx, dy);
      const double error = hal::wrap_angle(std::atan2(dy, dx) - pose.yaw_rad);
      if (std::abs(error) > kTurnFirstRad && distance > 0.1) {  // face the target first
        turn_to(std::atan2(dy, dx));
        break;
      }
      // Slow down for the end of the leg: v^2 = 2 a d.
      const double v_stop = std::sqrt(2.0 * limits_.max_linear_accel_mps2 * distance);
      cmd.linear_mps = std::min({params_.cruise_mps, v_stop + 0.05, limits_.max_linear_mps}) * std::cos(error);
      cmd.angular_radps =
          std::clamp(params_.heading_gain * (distance > 0.1 ? error : hal::wrap_angle(t.yaw_rad - pose.yaw_rad)),
                     -limits_.max_angular_radps, limits_.max_angular_radps);
      break;
    }
    case Action::kTurnLeft:
    case Action::kTurnRight: turn_to(t.yaw_rad); break;
    case Action::kWait:
    case Action::kStop: break;
  }
  return cmd;
}

}  // namespace ahead::planning
