#include "sim_hal/base_firmware.hpp"

#include <algorithm>
#include <cstdlib>

namespace ahead::sim {
namespace agilex = hal::agilex;
namespace {

int64_t approach(int64_t value, int64_t target, int64_t step) {
  if (value < target) return std::min(value + step, target);
  return std::max(value - step, target);
}

// floor(a / b) for b > 0: the reported millimetres never jump when the travel changes sign.
int64_t floor_div(int64_t a, int64_t b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }

}  // namespace

void BaseFirmware::configure(const BaseFirmwareParams& params) noexcept {
  *this = BaseFirmware{};
  params_ = params;
}

agilex::VehicleState BaseFirmware::vehicle_state() const noexcept {
  if (estop_latched_) return agilex::VehicleState::kEStop;
  return fault_bits_ != 0 ? agilex::VehicleState::kFault : agilex::VehicleState::kNormal;
}

bool BaseFirmware::may_move() const noexcept {
  return mode_ == agilex::ControlMode::kCan && vehicle_state() == agilex::VehicleState::kNormal;
}

void BaseFirmware::set_estop(bool pressed) noexcept {
  estop_ = pressed;
  estop_latched_ = estop_latched_ || pressed;
}

void BaseFirmware::on_frame(const hal::CanFrame& frame) noexcept {
  ++counters_.frames;
  agilex::DecodeError e = agilex::DecodeError::kWrongId;
  switch (frame.extended() ? 0u : frame.identifier()) {
    case agilex::kMotionCommandId: {
      agilex::MotionCommandFrame c;
      e = agilex::decode(frame, c);
      if (e == agilex::DecodeError::kBadChecksum) {
        ++counters_.bad_checksum;
        return;
      }
      if (e != agilex::DecodeError::kNone) break;
      if (have_counter_ && c.counter == last_counter_) {
        ++counters_.repeated_counter;
        return;
      }
      // A well-formed new command is contact with the host, even one the state ignores.
      have_counter_ = true;
      last_counter_ = c.counter;
      last_command_us_ = watchdog_from_us_ = time_us_;
      if (mode_ != agilex::ControlMode::kCan) {
        ++counters_.ignored_in_standby;
        return;
      }
      if (!may_move()) {
        ++counters_.ignored_in_fault;
        return;
      }
      ++counters_.valid_commands;
      // The base's own limits, whatever the host asks.
      target_linear_mmps_ = std::clamp<int32_t>(c.linear_mmps, -params_.max_reverse_mmps, params_.max_linear_mmps);
      target_angular_mradps_ =
          std::clamp<int32_t>(c.angular_mradps, -params_.max_angular_mradps, params_.max_angular_mradps);
      return;
    }
    case agilex::kControlModeId: {
      agilex::ControlModeFrame m;
      if ((e = agilex::decode(frame, m)) != agilex::DecodeError::kNone) break;
      if (m.mode != mode_) {
        ++counters_.mode_changes;
        mode_ = m.mode;
        watchdog_from_us_ = time_us_;  // the timeout counts from the switch
        target_linear_mmps_ = target_angular_mradps_ = 0;
      }
      return;
    }
    case agilex::kClearFaultsId: {
      agilex::ClearFaultsFrame c;
      if ((e = agilex::decode(frame, c)) != agilex::DecodeError::kNone) break;
      if (c.which == 0) {
        ++counters_.clears;
        fault_bits_ = 0;
        estop_latched_ = estop_;  // a pressed button stays an e-stop
        watchdog_from_us_ = time_us_;
      }
      return;
    }
    default: break;
  }
  if (e == agilex::DecodeError::kWrongId) {
    ++counters_.other_ids;
  } else {
    ++counters_.bad_length;
  }
}

int BaseFirmware::tick(std::span<hal::CanFrame, kMaxFramesPerTick> out) noexcept {
  time_us_ += params_.loop_period_us;
  // Watchdog: in CAN control, no valid command for the timeout -> latch lost contact.
  if (mode_ == agilex::ControlMode::kCan && (fault_bits_ & agilex::kFaultLostContact) == 0 &&
      time_us_ - watchdog_from_us_ >= static_cast<int64_t>(params_.command_timeout_ms) * 1000) {
    fault_bits_ |= agilex::kFaultLostContact;
    ++counters_.lost_contact;
  }
  if (!may_move()) target_linear_mmps_ = target_angular_mradps_ = 0;

  // Plant: speeds approach the target at the acceleration limits, then the wheels move.
  // Units: mm/s^2 * us / 1000 = um/s per tick; um/s * ms = nm... kept as nm/s * ms = pm.
  const int64_t dt_us = params_.loop_period_us;
  const int64_t dt_ms = dt_us / 1000;
  linear_umps_ =
      approach(linear_umps_, int64_t{target_linear_mmps_} * 1000, int64_t{params_.linear_accel_mmps2} * dt_us / 1000);
  angular_uradps_ = approach(angular_uradps_, int64_t{target_angular_mradps_} * 1000,
                             int64_t{params_.angular_accel_mradps2} * dt_us / 1000);
  counters_.max_abs_linear_mmps = std::max(counters_.max_abs_linear_mmps, std::abs(linear_mmps()));
  counters_.max_abs_angular_mradps = std::max(counters_.max_abs_angular_mradps, std::abs(angular_mradps()));
  // Wheel speeds in nm/s: v * 1000 -/+ w * track / 2 (urad/s * mm = nm/s); times ms = pm.
  const int64_t half_turn_nmps = angular_uradps_ * params_.wheel_track_mm / 2;
  left_pm_ += (linear_umps_ * 1000 - half_turn_nmps) * dt_ms;
  right_pm_ += (linear_umps_ * 1000 + half_turn_nmps) * dt_ms;

  // Periodic frames: sent on the tick that crosses each period's boundary.
  const auto due = [&](int64_t period_ns) {
    const int64_t period_us = period_ns / 1000;
    return (time_us_ - dt_us) / period_us != time_us_ / period_us;
  };
  int n = 0;
  if (due(agilex::kSystemStatePeriodNs)) {
    out[static_cast<size_t>(n++)] = agilex::encode(
        agilex::SystemStateFrame{vehicle_state(), mode_, params_.battery_dv, fault_bits_, state_counter_++});
  }
  if (due(agilex::kMotionStatePeriodNs)) {
    out[static_cast<size_t>(n++)] = agilex::encode(
        agilex::MotionStateFrame{static_cast<int16_t>(linear_mmps()), static_cast<int16_t>(angular_mradps())});
    out[static_cast<size_t>(n++)] =
        agilex::encode(agilex::OdometryFrame{static_cast<int32_t>(floor_div(left_pm_, 1'000'000'000)),
                                             static_cast<int32_t>(floor_div(right_pm_, 1'000'000'000))});
  }
  return n;
}

}  // namespace ahead::sim
