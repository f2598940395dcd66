#include "hal/can_base.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace ahead::hal {
namespace {

constexpr int kMaxFramesPerPoll = 64;  // bounds one poll's work (the base sends ~120 frames/s)
// No software queue stands between the driver and the bus: a frame goes now or never.
constexpr int64_t kSendDeadlineNs = 1'000'000;

}  // namespace

CanBase::CanBase(CanBus& bus, const CanBaseParams& params, const rt::Clock* clock, const rt::Clock* bus_clock)
    : bus_(bus), params_(params), clock_(clock), bus_clock_(bus_clock) {}

int64_t CanBase::bus_now_ns() const noexcept {
  return bus_clock_ != nullptr ? bus_clock_->now_ns() : rt::monotonic_now_ns();
}

int64_t CanBase::to_loop_clock(int64_t bus_ns) const noexcept {
  return bus_ns - bus_now_ns() + (clock_ != nullptr ? clock_->now_ns() : rt::monotonic_now_ns());
}

bool CanBase::wait_for_base(int64_t timeout_ns, std::string& error) {
  rt::MonotonicClock clock;
  const int64_t start = rt::monotonic_now_ns();
  int64_t next_probe = start;
  while (rt::monotonic_now_ns() - start < timeout_ns) {
    poll();
    if (state_stamp_ns_ >= 0) return true;
    if (rt::monotonic_now_ns() >= next_probe) {
      (void)send(agilex::encode(agilex::ControlModeFrame{agilex::ControlMode::kStandby}));  // counted by the bus
      next_probe += 100'000'000;
    }
    clock.sleep_until_ns(rt::monotonic_now_ns() + 5'000'000);
  }
  const CanBusStats& s = bus_.stats();
  char seconds[32];
  std::snprintf(seconds, sizeof seconds, "%.1f", static_cast<double>(timeout_ns) * 1e-9);
  error = std::string("the base never answered on ") + bus_.name() + ": no system state frame (0x211) within " +
          seconds + " s";
  if (s.tx_errors + s.rx_errors > 0) error += " (the bus refused frames: is anything listening there?)";
  if (stats_.other_frames + stats_.bad_frames > 0)
    error += " (" + std::to_string(stats_.other_frames + stats_.bad_frames) + " frames that were not the base's)";
  return false;
}

void CanBase::poll() noexcept {
  CanRxFrame rx;
  for (int i = 0; i < kMaxFramesPerPoll && bus_.receive(rx); ++i) handle(rx);
}

void CanBase::handle(const CanRxFrame& rx) noexcept {
  const CanFrame& f = rx.frame;
  agilex::DecodeError e = agilex::DecodeError::kWrongId;
  switch (f.extended() ? 0u : f.identifier()) {
    case agilex::kSystemStateId:
      if ((e = agilex::decode(f, state_)) == agilex::DecodeError::kNone) {
        state_stamp_ns_ = rx.stamp_ns;
        ++stats_.state_frames;
        if (state_.mode == agilex::ControlMode::kCan) {
          if (host_enabled_) can_control_confirmed_ = true;
        } else if (host_enabled_ && can_control_confirmed_) {
          host_fault_bits_ |= kBaseFaultLeftCanControl;  // not taken back: someone else decided
        }
      }
      break;
    case agilex::kMotionStateId: {
      agilex::MotionStateFrame m;
      if ((e = agilex::decode(f, m)) == agilex::DecodeError::kNone) {
        ++stats_.motion_frames;
        odometry_.linear_mps = agilex::from_milli(m.linear_mmps);
        odometry_.angular_radps = agilex::from_milli(m.angular_mradps);
      }
      break;
    }
    case agilex::kOdometryId: {
      agilex::OdometryFrame w;
      if ((e = agilex::decode(f, w)) == agilex::DecodeError::kNone) {
        ++stats_.odometry_frames;
        if (!have_odometry_) {
          odometry_.pose = origin_;
        } else {
          // Differential drive, midpoint heading; the counters wrap as int32 (mod 2^32).
          const double left_m =
              static_cast<int32_t>(static_cast<uint32_t>(w.left_mm) - static_cast<uint32_t>(last_wheels_.left_mm)) *
              1e-3;
          const double right_m =
              static_cast<int32_t>(static_cast<uint32_t>(w.right_mm) - static_cast<uint32_t>(last_wheels_.right_mm)) *
              1e-3;
          const double forward_m = 0.5 * (left_m + right_m);
          const double dyaw_rad = (right_m - left_m) / params_.wheel_track_m;
          Pose2D& p = odometry_.pose;
          const double mid_yaw = p.yaw_rad + 0.5 * dyaw_rad;
          p.x_m += forward_m * std::cos(mid_yaw);
          p.y_m += forward_m * std::sin(mid_yaw);
          p.yaw_rad = wrap_angle(p.yaw_rad + dyaw_rad);
        }
        last_wheels_ = w;
        have_odometry_ = true;
        odometry_.stamp_ns = rx.stamp_ns;
      }
      break;
    }
    default: break;
  }
  if (e == agilex::DecodeError::kWrongId) {
    ++stats_.other_frames;
  } else if (e != agilex::DecodeError::kNone) {
    ++stats_.bad_frames;
  }
}

rt::Status CanBase::send(const CanFrame& frame) noexcept {
  const rt::Status s = bus_.send(frame, rt::monotonic_now_ns() + kSendDeadlineNs);
  const CanBusStats& b = bus_.stats();
  if (bus_.bus_off() || b.consecutive_tx_drops >= kCanTxDropsToFault) host_fault_bits_ |= kBaseFaultCanBus;
  return s;
}

BaseState CanBase::state_now() const noexcept {
  if (state_stamp_ns_ < 0 || bus_now_ns() - state_stamp_ns_ > params_.status_timeout_ns) return BaseState::kLost;
  if (state_.state == agilex::VehicleState::kEStop) return BaseState::kEStop;
  if (state_.state == agilex::VehicleState::kFault || state_.fault_bits != 0 || host_fault_bits_ != 0)
    return BaseState::kFault;
  return host_enabled_ && state_.mode == agilex::ControlMode::kCan ? BaseState::kEnabled : BaseState::kDisabled;
}

rt::Status CanBase::enable() noexcept {
  poll();
  const BaseState state = state_now();
  if (state == BaseState::kLost) return {rt::StatusCode::kUnavailable, "base lost (no state frame)"};
  if (state == BaseState::kEStop) return {rt::StatusCode::kUnavailable, "e-stop engaged"};
  if (state == BaseState::kFault) return {rt::StatusCode::kUnavailable, "latched fault: clear_faults() first"};
  ++stats_.mode_requests;
  if (rt::Status s = send(agilex::encode(agilex::ControlModeFrame{agilex::ControlMode::kCan})); !s) return s;
  host_enabled_ = true;
  can_control_confirmed_ = state_.mode == agilex::ControlMode::kCan;
  last_mode_request_ns_ = bus_now_ns();
  return rt::Status::ok();
}

rt::Status CanBase::disable() noexcept {
  host_enabled_ = can_control_confirmed_ = false;
  const rt::Status zero = send(agilex::encode(agilex::MotionCommandFrame{0, 0, ++counter_}));
  ++stats_.mode_requests;
  const rt::Status standby = send(agilex::encode(agilex::ControlModeFrame{agilex::ControlMode::kStandby}));
  return zero ? standby : zero;
}

rt::Status CanBase::clear_faults() noexcept {
  host_fault_bits_ = 0;
  can_control_confirmed_ = false;  // still enabled: ask for CAN control again
  ++stats_.clear_requests;
  return send(agilex::encode(agilex::ClearFaultsFrame{0}));
}

rt::Status CanBase::send_velocity(const VelocityCommand& command) noexcept {
  if (!host_enabled_) return {rt::StatusCode::kUnavailable, "base not enabled"};
  poll();
  const BaseState state = state_now();
  const bool finite = std::isfinite(command.linear_mps) && std::isfinite(command.angular_radps);
  double linear =
      finite ? std::clamp(command.linear_mps, -params_.limits.max_reverse_mps, params_.limits.max_linear_mps) : 0.0;
  double angular =
      finite ? std::clamp(command.angular_radps, -params_.limits.max_angular_radps, params_.limits.max_angular_radps)
             : 0.0;
  const bool motion = linear != 0.0 || angular != 0.0;
  if (state != BaseState::kEnabled) linear = angular = 0.0;  // zero keeps the link alive and asks for nothing
  // Not in CAN control since enable(): ask again (the mode frame may have been lost).
  const int64_t now = bus_now_ns();
  if (state == BaseState::kDisabled && !can_control_confirmed_ &&
      now - last_mode_request_ns_ >= params_.mode_retry_ns) {
    last_mode_request_ns_ = now;
    ++stats_.mode_requests;
    (void)send(agilex::encode(agilex::ControlModeFrame{agilex::ControlMode::kCan}));  // counted by the bus
  }
  const rt::Status sent =
      send(agilex::encode(agilex::MotionCommandFrame{agilex::to_milli(linear), agilex::to_milli(angular), ++counter_}));
  if (sent) {
    ++stats_.commands_sent;
  } else {
    ++stats_.commands_dropped;
  }
  if (!finite) return {rt::StatusCode::kInvalidArgument, "non-finite velocity command (zero sent)"};
  if (state != BaseState::kEnabled && motion) {
    switch (state) {
      case BaseState::kEStop: return {rt::StatusCode::kUnavailable, "base in e-stop"};
      case BaseState::kFault: return {rt::StatusCode::kUnavailable, "base in fault"};
      case BaseState::kLost: return {rt::StatusCode::kUnavailable, "base lost"};
      default: return {rt::StatusCode::kUnavailable, "base not in CAN control yet"};
    }
  }
  return sent;
}

rt::Status CanBase::read_odometry(OdometrySample& out) noexcept {
  poll();
  if (!have_odometry_) return {rt::StatusCode::kUnavailable, "no odometry frame yet"};
  out = odometry_;
  out.stamp_ns = to_loop_clock(odometry_.stamp_ns);
  return rt::Status::ok();
}

rt::Status CanBase::read_status(BaseStatus& out) noexcept {
  poll();
  out.state = state_now();
  out.stamp_ns = state_stamp_ns_ < 0 ? -1 : to_loop_clock(state_stamp_ns_);
  out.fault_bits = static_cast<uint16_t>(state_.fault_bits | host_fault_bits_);
  out.control_mode = static_cast<uint8_t>(state_.mode);
  out.battery_v = state_stamp_ns_ < 0 ? -1.0f : static_cast<float>(state_.battery_dv) * 0.1f;
  stats_.last_state_ns = out.stamp_ns;
  if (out.state == BaseState::kLost && !lost_) {
    ++stats_.lost_events;
    if (stats_.lost_detected_ns < 0) {
      stats_.lost_detected_ns = to_loop_clock(bus_now_ns());
      stats_.lost_last_state_ns = out.stamp_ns;
    }
  }
  lost_ = out.state == BaseState::kLost;
  return rt::Status::ok();
}

}  // namespace ahead::hal
